//! Issue 16: the next-order strain kernels (`nonlinear_strain_energy`, `nonlinear_strain`)
//! of every checked-in element and of a macro-built C¹-axial one.
//!
//! - against the exact derivation (`ked_codegen::nonlinear`), evaluated in exact rational
//!   arithmetic at dyadic points (exactly representable in f64), rounded once at the end;
//! - the force against central differences of the emitted energy, the tangent against
//!   central differences of the emitted force, each flag on its own and all together;
//! - physics: the energy of uniform curvature and of uniform axial strain with curvature
//!   against their closed forms, the tangent of a uniform axial strain against the linear
//!   geometric stiffness K_G at the same axial force, the chord force of a bent link against
//!   EA × its foreshortening / L.

use ked_codegen::poly::{rational_to_f64, Poly, Var};
use ked_codegen::{derive, ElementSpec};
use num_bigint_free::exact_eval;

ked_derive::element_kernels!(continuity = 2, axial_continuity = 1, module = quintic_axial_c1);

type Energy = fn(f64, f64, &[f64]) -> [f64; 2];
type Strain = fn((bool, bool, bool), f64, f64, &[f64]) -> (Vec<f64>, Vec<Vec<f64>>);

/// One kernel module through slices, so that every element runs the same tests.
struct Module {
    name: &'static str,
    spec: ElementSpec,
    labels: &'static [&'static str],
    energy: Energy,
    strain: Strain,
    geometric: fn(f64, f64, f64, f64) -> Vec<Vec<f64>>,
}

macro_rules! module {
    ($m:ident, $spec:expr) => {{
        use $m as k;
        Module {
            name: stringify!($m),
            spec: $spec,
            labels: &k::DOF_LABELS,
            energy: |l, ea, q| k::nonlinear_strain_energy(l, ea, q.try_into().unwrap()),
            strain: |flags, l, ea, q| {
                let q: &[f64; k::DOFS] = q.try_into().unwrap();
                let (f, t) = match flags {
                    (true, true, true) => k::nonlinear_strain::<true, true, true>(l, ea, q),
                    (true, false, false) => k::nonlinear_strain::<true, false, false>(l, ea, q),
                    (false, true, false) => k::nonlinear_strain::<false, true, false>(l, ea, q),
                    (false, false, true) => k::nonlinear_strain::<false, false, true>(l, ea, q),
                    (true, true, false) => k::nonlinear_strain::<true, true, false>(l, ea, q),
                    (false, false, false) => k::nonlinear_strain::<false, false, false>(l, ea, q),
                    (a, b, c) => panic!("flags {a} {b} {c} not instantiated here"),
                };
                (f.to_vec(), t.iter().map(|r| r.to_vec()).collect())
            },
            geometric: |l, p0, p1, p2| k::geometric_stiffness(l, p0, p1, p2).iter().map(|r| r.to_vec()).collect(),
        }
    }};
}

use ked_kernels::{cubic, quintic, septic};

fn modules() -> Vec<Module> {
    vec![
        module!(cubic, ElementSpec::CUBIC),
        module!(quintic, ElementSpec::QUINTIC),
        module!(septic, ElementSpec::SEPTIC),
        module!(quintic_axial_c1, ElementSpec::new(2, 1).unwrap()),
    ]
}

mod num_bigint_free {
    use ked_codegen::poly::{Poly, Var};
    use num_rational::BigRational;
    use num_traits::{One, Zero};

    /// The exact value of `p` with every variable replaced by a rational.
    pub fn exact_eval(p: &Poly, value: &dyn Fn(Var) -> BigRational) -> BigRational {
        let mut sum = BigRational::zero();
        for (m, c) in p.terms() {
            let mut t = c.clone();
            for &(v, e) in m.factors() {
                let x = value(v);
                let xe = (0..e.unsigned_abs()).fold(BigRational::one(), |acc, _| acc * &x);
                t = if e >= 0 { t * xe } else { t / xe };
            }
            sum += t;
        }
        sum
    }
}

/// A dyadic rational k / 2^s, exactly an f64.
fn dyadic(k: i64, s: u32) -> (f64, num_rational::BigRational) {
    let r = num_rational::BigRational::new(k.into(), (1i64 << s).into());
    (rational_to_f64(&r), r)
}

/// A test point: L = 5/8, EA = 3·2^20 (of the order of the strip's 5.6e6 N in ratio to
/// its slopes), DOFs of the size of the deflections at high speed (slopes ~1e-2,
/// displacements ~1e-3 L, axial ~1e-4 L), each a distinct dyadic rational.
struct Point {
    l: (f64, num_rational::BigRational),
    ea: (f64, num_rational::BigRational),
    q: Vec<(f64, num_rational::BigRational)>,
}

fn point(m: &Module, seed: i64) -> Point {
    let q = m
        .labels
        .iter()
        .enumerate()
        .map(|(i, label)| {
            let k = ((i as i64 + 3) * (seed + 7) * 37) % 61 - 30; // -30..30, varied
            let derivative = label.matches('\'').count() + if label.contains("^(") { 4 } else { 0 };
            // Axial DOFs smaller than transverse ones, as in a link; higher derivatives O(1/L^d).
            let base = if label.starts_with('u') { 20 } else { 16 };
            dyadic(k, base - 2 * derivative.min(3) as u32)
        })
        .collect();
    Point {
        l: dyadic(5, 3),
        ea: dyadic(3 << 20, 0),
        q,
    }
}

impl Point {
    fn qf(&self) -> Vec<f64> {
        self.q.iter().map(|(f, _)| *f).collect()
    }
    fn exact(&self, p: &Poly) -> f64 {
        rational_to_f64(&exact_eval(p, &|v| match v {
            Var::L => self.l.1.clone(),
            Var::EA => self.ea.1.clone(),
            Var::Q(i) => self.q[i as usize].1.clone(),
            other => panic!("unexpected {}", other.name()),
        }))
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

fn flat(t: &[Vec<f64>]) -> Vec<f64> {
    t.iter().flatten().copied().collect()
}

const SINGLE: [(bool, bool, bool); 3] = [(true, false, false), (false, true, false), (false, false, true)];
const ALL: (bool, bool, bool) = (true, true, true);

/// Every kernel against its exact formula at three points. Tolerance 1e-13 of the largest
/// entry of the output: the kernels sum up to a few hundred terms of mixed sign with
/// correctly rounded constants, so their rounding is a few hundred ulps of the largest
/// term at worst; a wrong coefficient is off by O(1).
#[test]
fn kernels_match_the_exact_derivation() {
    let mut worst = 0.0f64;
    for m in modules() {
        let nl = derive(m.spec).unwrap().nonlinear;
        for seed in 0..3 {
            let p = point(&m, seed);
            let q = p.qf();
            let e = (m.energy)(p.l.0, p.ea.0, &q);
            let ex = [p.exact(&nl.cubic_energy), p.exact(&nl.quartic_energy)];
            for (a, b) in e.iter().zip(ex) {
                let rel = (a - b).abs() / b.abs();
                worst = worst.max(rel);
                assert!(rel < 1e-13, "{} energy {a} vs exact {b}", m.name);
            }
            let parts = [
                (&nl.axial_force, &nl.axial_force_tangent),
                (&nl.foreshortening, &nl.foreshortening_tangent),
                (&nl.quartic, &nl.quartic_tangent),
            ];
            for (flags, (force, tangent)) in SINGLE.into_iter().zip(parts) {
                let (f, t) = (m.strain)(flags, p.l.0, p.ea.0, &q);
                let fx: Vec<f64> = force.entries().iter().map(|e| p.exact(e)).collect();
                let tx: Vec<f64> = tangent.entries().iter().map(|e| p.exact(e)).collect();
                for (got, want) in [(f, fx), (flat(&t), tx)] {
                    let scale = max_abs(&want);
                    assert!(scale > 0.0, "{} {flags:?}: the exact value vanishes at the test point", m.name);
                    for (a, b) in got.iter().zip(&want) {
                        worst = worst.max((a - b).abs() / scale);
                        assert!((a - b).abs() <= 1e-13 * scale, "{} {flags:?}: {a} vs exact {b} (scale {scale})", m.name);
                    }
                }
            }
            // All three together are the sum of the three.
            let (f, t) = (m.strain)(ALL, p.l.0, p.ea.0, &q);
            let sum_f: Vec<f64> = (0..q.len())
                .map(|i| SINGLE.iter().map(|&s| (m.strain)(s, p.l.0, p.ea.0, &q).0[i]).sum())
                .collect();
            assert!(f.iter().zip(&sum_f).all(|(a, b)| (a - b).abs() <= 1e-14 * max_abs(&sum_f)), "{}", m.name);
            let n = q.len();
            assert!(
                (0..n).all(|i| (0..n).all(|j| (t[i][j] - t[j][i]).abs() <= 1e-14 * max_abs(&flat(&t)))),
                "{}: tangent not symmetric",
                m.name
            );
            // No effect switched on: nothing.
            let (f0, t0) = (m.strain)((false, false, false), p.l.0, p.ea.0, &q);
            assert!(f0.iter().chain(t0.iter().flatten()).all(|&v| v == 0.0));
        }
    }
    eprintln!("largest difference from the exact derivation, relative to the output's largest entry: {worst:.2e}");
}

/// (4 D(h/2) − D(h)) / 3 of central differences D(h) = (g(x+h) − g(x−h)) / 2h. The
/// central difference of a polynomial of degree ≤ 4 is g′ + h² g‴/6 exactly (the h⁴ term
/// needs a fifth derivative), so this Richardson step is exact but for rounding; h can be
/// large (a tenth of the DOFs' size) and the rounding is ~1e-14 of the derivative.
fn richardson(g: &dyn Fn(f64) -> Vec<f64>, h: f64) -> Vec<f64> {
    let d = |h: f64| -> Vec<f64> { g(h).iter().zip(g(-h)).map(|(a, b)| (a - b) / (2.0 * h)).collect() };
    d(h / 2.0).iter().zip(d(h)).map(|(a, b)| (4.0 * a - b) / 3.0).collect()
}

/// Tolerance of the finite-difference checks, relative to the largest entry of the
/// derivative: 1e-9, far above the rounding of the differences (the energy and force are
/// differenced across steps of a tenth of the DOF, losing about one digit) and far below
/// an error of the derivation (O(1)).
const FD_TOL: f64 = 1e-9;

#[test]
fn force_is_the_gradient_of_the_emitted_energy() {
    for m in modules() {
        for seed in 0..3 {
            let p = point(&m, seed);
            let q = p.qf();
            let (f, _) = (m.strain)(ALL, p.l.0, p.ea.0, &q);
            let scale = max_abs(&f);
            for i in 0..q.len() {
                let h = 0.1 * q[i].abs().max(1e-6);
                let g = |d: f64| {
                    let mut qq = q.clone();
                    qq[i] += d;
                    let e = (m.energy)(p.l.0, p.ea.0, &qq);
                    vec![e[0] + e[1]]
                };
                let fd = richardson(&g, h)[0];
                assert!(
                    (fd - f[i]).abs() <= FD_TOL * scale,
                    "{} dof {}: force {} vs FD of the energy {fd}",
                    m.name,
                    m.labels[i],
                    f[i]
                );
            }
        }
    }
}

#[test]
fn tangent_is_the_jacobian_of_the_emitted_force() {
    for m in modules() {
        for flags in SINGLE.into_iter().chain([ALL]) {
            let p = point(&m, 1);
            let q = p.qf();
            let (_, t) = (m.strain)(flags, p.l.0, p.ea.0, &q);
            let scale = max_abs(&flat(&t));
            for j in 0..q.len() {
                let h = 0.1 * q[j].abs().max(1e-6);
                let g = |d: f64| {
                    let mut qq = q.clone();
                    qq[j] += d;
                    (m.strain)(flags, p.l.0, p.ea.0, &qq).0
                };
                let fd = richardson(&g, h);
                for i in 0..q.len() {
                    assert!(
                        (fd[i] - t[i][j]).abs() <= FD_TOL * scale,
                        "{} {flags:?} ({}, {}): {} vs FD {}",
                        m.name,
                        m.labels[i],
                        m.labels[j],
                        t[i][j],
                        fd[i]
                    );
                }
            }
        }
    }
}

/// DOFs of the field u = ε₀ x, w = κ x²/2 (every element of the family holds both exactly:
/// u′ = ε₀, w′ = κx, w″ = κ, higher derivatives zero).
fn uniform(m: &Module, l: f64, eps0: f64, kappa: f64) -> Vec<f64> {
    m.labels
        .iter()
        .map(|label| match *label {
            "u(L)" => eps0 * l,
            "u'(0)" | "u'(L)" => eps0,
            "w(L)" => kappa * l * l / 2.0,
            "w'(L)" => kappa * l,
            "w''(0)" | "w''(L)" => kappa,
            _ => 0.0,
        })
        .collect()
}

/// Closed forms of ε = u′ + ½w′² for u = ε₀x, w = κx²/2 over 0 ≤ x ≤ L:
/// V₃ = ½EA ∫ ε₀ κ² x² dx = EA ε₀ κ² L³/6, V₄ = ⅛EA ∫ κ⁴ x⁴ dx = EA κ⁴ L⁵/40. Tolerance 1e-13:
/// a few ulps of a sum of terms of one sign.
#[test]
fn energy_of_uniform_curvature_and_strain_is_the_closed_form() {
    let (l, ea, eps0, kappa): (f64, f64, f64, f64) = (0.254, 5.6e6, 2e-4, 0.3);
    for m in modules() {
        let q = uniform(&m, l, eps0, kappa);
        let [v3, v4] = (m.energy)(l, ea, &q);
        let (c3, c4) = (ea * eps0 * kappa * kappa * l.powi(3) / 6.0, ea * kappa.powi(4) * l.powi(5) / 40.0);
        assert!((v3 - c3).abs() <= 1e-13 * c3, "{}: V3 {v3} vs {c3}", m.name);
        assert!((v4 - c4).abs() <= 1e-13 * c4, "{}: V4 {v4} vs {c4}", m.name);
    }
}

/// A uniform axial strain ε₀ with the link straight: the tangent of the nonlinear terms is
/// the linear theory's geometric stiffness at the axial force P = EA ε₀ (`geometric_stiffness`
/// with p0 = EA ε₀), and the force on the slope vanishes (w = 0). Tolerance 1e-13 of the
/// largest entry (rounding of two different straight-line programs of the same numbers).
#[test]
fn tangent_of_uniform_axial_strain_is_the_linear_geometric_stiffness() {
    let (l, ea, eps0) = (0.254, 5.6e6, -3e-4);
    for m in modules() {
        let q = uniform(&m, l, eps0, 0.0);
        let (f, t) = (m.strain)(ALL, l, ea, &q);
        let k_g = (m.geometric)(l, ea * eps0, 0.0, 0.0);
        let scale = max_abs(&flat(&k_g));
        assert!(scale > 0.0);
        for (a, b) in flat(&t).iter().zip(flat(&k_g)) {
            assert!((a - b).abs() <= 1e-13 * scale, "{}: tangent {a} vs K_G {b}", m.name);
        }
        assert!(f.iter().all(|v| v.abs() <= 1e-13 * scale * l), "{}: force {f:?} of a straight link", m.name);
    }
}

/// A link bent to uniform curvature with u = 0: its chord shortens by δ = ½ ∫ w′² dx =
/// κ²L³/6, and the foreshortening force on the axial DOFs is EA δ / L at the ends, pulling
/// them apart (−EAδ/L on u(0), +EAδ/L on u(L)), zero on higher axial derivatives of the
/// linear-axial elements. This is the coupling of the bending to the chord.
#[test]
fn foreshortening_force_is_ea_times_the_chord_shortening_over_length() {
    let (l, ea, kappa): (f64, f64, f64) = (0.254, 5.6e6, 0.3);
    let delta = kappa * kappa * l.powi(3) / 6.0;
    for m in modules().into_iter().filter(|m| m.spec.axial_continuity == 0) {
        let q = uniform(&m, l, 0.0, kappa);
        let (f, _) = (m.strain)((false, true, false), l, ea, &q);
        let expect = ea * delta / l;
        for (label, v) in m.labels.iter().zip(&f) {
            let want = match *label {
                "u(0)" => -expect,
                "u(L)" => expect,
                _ => 0.0,
            };
            assert!((v - want).abs() <= 1e-13 * expect, "{} {label}: {v} vs {want}", m.name);
        }
    }
}

/// The exact derivation agrees with the same closed form symbolically (no rounding at all).
#[test]
fn exact_chord_shortening_is_the_closed_form() {
    let e = derive(ElementSpec::QUINTIC).unwrap();
    let kappa = 3i64; // κ = 3, L symbolic: V₃ with u′ = ε₀ = 1/2 is EA ε₀ κ² L³ / 6
    let mut v3 = e.nonlinear.cubic_energy.clone();
    for (i, d) in e.dofs.iter().enumerate() {
        let label = d.label();
        let value = match label.as_str() {
            "u(L)" => Poly::var(Var::L).scale(&ked_codegen::poly::rat(1, 2)),
            "w(L)" => Poly::var_pow(Var::L, 2).scale(&ked_codegen::poly::rat(kappa, 2)),
            "w'(L)" => Poly::var(Var::L).scale(&ked_codegen::poly::rat(kappa, 1)),
            "w''(0)" | "w''(L)" => Poly::int(kappa),
            _ => Poly::zero(),
        };
        v3 = v3.substitute(Var::Q(i as u16), &value).unwrap();
    }
    let expected = Poly::var(Var::EA).mul(&Poly::var_pow(Var::L, 3)).scale(&ked_codegen::poly::rat(9, 12));
    assert_eq!(v3, expected);
}

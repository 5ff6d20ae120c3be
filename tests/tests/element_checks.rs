//! Checks of the derived elements beyond the thesis' printed tables.
//!
//! The thesis audit compares ked with what Hossne printed; these tests ask whether what
//! ked derives is right on its own terms, for every element it is likely to be asked for
//! (transverse continuity k = 1..4 with linear axial `u`, and k = 2 with C¹ axial `u`):
//!
//! - exact structure: symmetry, skewness, the split of K_D, and the thesis' closed forms
//!   (7.24–7.29) as polynomial identities;
//! - exact mechanics of the stiffness: rigid-body motions cost no strain energy, and
//!   every polynomial field the element can represent is interpolated and strained exactly;
//! - exact shape functions: each one meets its nodal conditions;
//! - numerical cross-checks in f64, computed by a different route: the integrals by
//!   Gauss–Legendre quadrature, the cubic element against the textbook beam, and the whole
//!   equation of motion against Lagrange's equations evaluated by quadrature and finite
//!   differences in a fixed (global) frame.

use std::f64::consts::PI;
use std::sync::OnceLock;

use ked_codegen::matrix::Matrix;
use ked_codegen::parse::parse;
use ked_codegen::poly::{Poly, Var};
use ked_codegen::shape::{dx, Field};
use ked_codegen::{derive, Element, ElementSpec};

// ---------------------------------------------------------------------------------------
// The elements under test, derived once for the whole file.

/// (transverse continuity k, axial continuity).
const SPECS: [(u32, u32); 5] = [(1, 0), (2, 0), (3, 0), (4, 0), (2, 1)];

fn elements() -> &'static [Element] {
    static ELEMENTS: OnceLock<Vec<Element>> = OnceLock::new();
    ELEMENTS.get_or_init(|| {
        SPECS
            .iter()
            .map(|&(k, a)| derive(ElementSpec::new(k, a).unwrap()).unwrap_or_else(|e| panic!("derive k={k} a={a}: {e}")))
            .collect()
    })
}

fn element(k: u32, a: u32) -> &'static Element {
    elements().iter().find(|e| e.spec.continuity == k && e.spec.axial_continuity == a).unwrap()
}

fn v(var: Var) -> Poly {
    Poly::var(var)
}

/// The first entry where two matrices differ, for failure messages.
fn first_difference(a: &Matrix, b: &Matrix) -> String {
    if (a.rows(), a.cols()) != (b.rows(), b.cols()) {
        return format!("sizes {}x{} and {}x{}", a.rows(), a.cols(), b.rows(), b.cols());
    }
    for i in 0..a.rows() {
        for j in 0..a.cols() {
            if a.get(i, j) != b.get(i, j) {
                return format!("({}, {}): {}  vs  {}", i + 1, j + 1, a.get(i, j), b.get(i, j));
            }
        }
    }
    "none".into()
}

fn assert_matrix_eq(e: &Element, what: &str, got: &Matrix, want: &Matrix) {
    assert!(got == want, "{}: {what} differs at {}", e.name(), first_difference(got, want));
}

/// A polynomial in x at node 0 (x = 0) or node 1 (x = L).
fn at_node(p: &Poly, node: u8) -> Poly {
    let x = if node == 0 { Poly::zero() } else { v(Var::L) };
    p.substitute(Var::X, &x).expect("shape functions have no negative powers of x")
}

fn d_dx(p: &Poly, n: u32) -> Poly {
    (0..n).fold(p.clone(), |acc, _| acc.diff(Var::X))
}

/// The element's nodal vector of the displacement field (u(x), w(x)), built from the DOF
/// list: the entry of DOF `d^j f/dx^j` at node n is that derivative of the field there.
fn nodal_vector(e: &Element, u: &Poly, w: &Poly) -> Matrix {
    Matrix::column(
        e.dofs
            .iter()
            .map(|d| {
                let f = match d.field {
                    Field::U => u,
                    Field::W => w,
                };
                at_node(&d_dx(f, d.derivative), d.node)
            })
            .collect(),
    )
}

fn x_pow(p: u32) -> Poly {
    Poly::var_pow(Var::X, p as i32)
}

/// sᵀ X s for a column s.
fn quadratic_form(x: &Matrix, s: &Matrix) -> Poly {
    s.transpose().mul(x).mul(s).get(0, 0).clone()
}

// ---------------------------------------------------------------------------------------
// 1. Exact structure of the equations of motion and the thesis' closed forms.

#[test]
fn mass_matrix_is_exactly_symmetric() {
    for e in elements() {
        assert!(e.eom.mass.is_symmetric(), "{}: M_D is not symmetric", e.name());
        assert!(e.eom.mass.nonzeros() > 0, "{}: M_D is empty", e.name());
    }
}

#[test]
fn elastic_stiffness_is_exactly_symmetric() {
    for e in elements() {
        assert!(e.integrals.k.is_symmetric(), "{}: K is not symmetric", e.name());
        assert!(e.integrals.k.nonzeros() > 0, "{}: K is empty", e.name());
    }
}

#[test]
fn gyroscopic_matrix_is_exactly_skew() {
    for e in elements() {
        assert!(e.eom.gyroscopic.is_skew(), "{}: gyroscopic matrix is not skew", e.name());
        // A zero matrix is trivially skew; the Coriolis coupling of u and w must exist.
        assert!(e.eom.gyroscopic.nonzeros() > 0, "{}: gyroscopic matrix is zero", e.name());
    }
}

/// 7.28: M_D s̈ − 2θ̇[A_D] ṡ + [K_D] s = (Q).
#[test]
fn gyroscopic_matrix_is_minus_two_thetadot_a_d() {
    for e in elements() {
        let want = e.a_d.scale(&v(Var::ThetaDot).scale(&ked_codegen::poly::rat(-2, 1)));
        assert_matrix_eq(e, "gyroscopic vs -2*thetadot*A_D", &e.eom.gyroscopic, &want);
    }
}

/// K_D has no parts but the elastic one, θ̇² times the centrifugal one and θ̈ times the
/// tangential one (so emitters can evaluate it from the three).
#[test]
fn dynamic_stiffness_is_elastic_plus_centrifugal_plus_tangential() {
    for e in elements() {
        let want = e
            .integrals
            .k
            .add(&e.centrifugal.scale(&v(Var::ThetaDot).pow(2)))
            .add(&e.tangential.scale(&v(Var::ThetaDDot)));
        assert_matrix_eq(e, "K_D vs K + thetadot^2 centrifugal + thetaddot tangential", &e.eom.dynamic_stiffness, &want);
    }
}

/// 7.24: [M_D] = m([M] + [B]).
#[test]
fn mass_matrix_is_m_times_m_plus_b() {
    for e in elements() {
        let want = e.integrals.m.add(&e.integrals.b).scale(&v(Var::M));
        assert_matrix_eq(e, "M_D vs m([M]+[B])", &e.eom.mass, &want);
    }
}

/// 7.29: [K_D] = [K] − θ̇²[M_D] − θ̈[A_D], so the centrifugal part is −[M_D].
#[test]
fn centrifugal_stiffness_is_minus_mass_matrix() {
    for e in elements() {
        assert_matrix_eq(e, "centrifugal vs -M_D", &e.centrifugal, &e.eom.mass.neg());
    }
}

/// 7.29: the tangential part is −[A_D] (not +[A_D] as the thesis' first K_D, after 7.26, has it).
#[test]
fn tangential_stiffness_is_minus_a_d() {
    for e in elements() {
        assert!(e.a_d.nonzeros() > 0, "{}: A_D is zero", e.name());
        assert_matrix_eq(e, "tangential vs -A_D", &e.tangential, &e.a_d.neg());
    }
}

/// 7.26: (Q) = mθ̇ẏ₁(E) − mẍ₁(E) − mθ̇ẋ₁(G) − mÿ₁(G) + mθ̇²(N) − mθ̈(L).
#[test]
fn load_vector_matches_thesis_7_26() {
    for e in elements() {
        let i = &e.integrals;
        let m = v(Var::M);
        let td = v(Var::ThetaDot);
        let e_coef = m.mul(&td).mul(&v(Var::Y1Dot)).sub(&m.mul(&v(Var::X1DDot)));
        let g_coef = m.mul(&td).mul(&v(Var::X1Dot)).add(&m.mul(&v(Var::Y1DDot))).neg();
        let n_coef = m.mul(&td.pow(2));
        let l_coef = m.mul(&v(Var::ThetaDDot)).neg();
        let want = i.e.scale(&e_coef).add(&i.g.scale(&g_coef)).add(&i.n.scale(&n_coef)).add(&i.l.scale(&l_coef));
        assert_matrix_eq(e, "Q vs 7.26", &e.eom.load, &want);
    }
}

// ---------------------------------------------------------------------------------------
// 2. Rigid-body motions and exact strain energy.

/// Checks K·v = 0 exactly for the nodal vector of the field (u, w).
fn assert_in_null_space(what: &str, u: &Poly, w: &Poly) {
    for e in elements() {
        let s = nodal_vector(e, u, w);
        assert!(s.nonzeros() > 0, "{}: the {what} vector is zero", e.name());
        let ks = e.integrals.k.mul(&s);
        assert!(
            ks.nonzeros() == 0,
            "{}: K·({what}) = {:?} is not zero",
            e.name(),
            ks.entries().iter().map(|p| p.to_plain()).collect::<Vec<_>>()
        );
    }
}

#[test]
fn axial_translation_is_in_null_space_of_k() {
    assert_in_null_space("axial translation u = 1", &Poly::one(), &Poly::zero());
}

#[test]
fn transverse_translation_is_in_null_space_of_k() {
    assert_in_null_space("transverse translation w = 1", &Poly::zero(), &Poly::one());
}

/// A small rotation of the element about node 1: w = x (w'(0) = w'(L) = 1, w(L) = L).
#[test]
fn small_rotation_is_in_null_space_of_k() {
    assert_in_null_space("small rotation w = x", &Poly::zero(), &v(Var::X));
}

/// The converse of the null-space tests: any field the element represents exactly is
/// strained exactly, sᵀKs = EA∫u'² + EI∫w''² (the patch test). With u = x, w = x²/2 this is
/// the constant strain and curvature case; higher powers check every column of K.
#[test]
fn strain_energy_of_representable_fields_is_exact() {
    for e in elements() {
        let (k, a) = (e.spec.continuity, e.spec.axial_continuity);
        let mut checked = 0;
        for q in 0..=2 * a + 1 {
            for p in 0..=2 * k + 1 {
                let (u, w) = (x_pow(q), x_pow(p));
                let s = nodal_vector(e, &u, &w);
                let (u1, w2) = (d_dx(&u, 1), d_dx(&w, 2));
                let want = u1
                    .mul(&u1)
                    .integrate(Var::X, Var::L)
                    .mul(&v(Var::EA))
                    .add(&w2.mul(&w2).integrate(Var::X, Var::L).mul(&v(Var::EI)));
                let got = quadratic_form(&e.integrals.k, &s);
                assert_eq!(got, want, "{}: strain energy of u = x^{q}, w = x^{p}", e.name());
                checked += usize::from(!want.is_zero());
            }
        }
        assert!(checked > 0);
    }
}

/// Positive semi-definite with exactly the three rigid-body zero eigenvalues, numerically:
/// a fourth zero would be a spurious (zero-energy) mode, a negative one an unstable element.
#[test]
fn stiffness_is_positive_semidefinite_with_three_zero_eigenvalues() {
    let (l, ea, ei) = (1.3, 2.1, 0.7);
    for e in elements() {
        let kx = &e.integrals.k;
        let n = kx.rows();
        let value = |var| match var {
            Var::L => l,
            Var::EA => ea,
            Var::EI => ei,
            other => panic!("unexpected {other:?} in K"),
        };
        let k = nalgebra::DMatrix::from_fn(n, n, |i, j| kx.get(i, j).eval(value));
        // The DOFs w^(j) of high j carry small shape functions, so K's own spectrum spans
        // ~1e-9 (k = 4) and a zero threshold would sit close to genuine eigenvalues.
        // D^-1/2 K D^-1/2 with D = diag K has the same number of zero, positive and negative
        // eigenvalues (Sylvester's law of inertia) and a spectrum spread of ~1e-4 at most.
        let d: Vec<f64> = (0..n).map(|i| k[(i, i)]).collect();
        assert!(d.iter().all(|&x| x > 0.0), "{}: diagonal of K not positive: {d:?}", e.name());
        let scaled = nalgebra::DMatrix::from_fn(n, n, |i, j| k[(i, j)] / (d[i] * d[j]).sqrt());
        let mut eig: Vec<f64> = scaled.symmetric_eigen().eigenvalues.iter().copied().collect();
        eig.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let max = eig[n - 1];
        // Rounding puts the zero eigenvalues near 1e-16·max; the genuine ones are above
        // 1e-5·max (printed), so 1e-10 separates them with a wide gap on either side.
        let tol = 1e-10 * max;
        let zeros = eig.iter().filter(|l| l.abs() <= tol).count();
        assert!(eig[0] >= -tol, "{}: negative eigenvalue {} (eigenvalues {eig:?})", e.name(), eig[0]);
        assert_eq!(zeros, 3, "{}: eigenvalues {eig:?}", e.name());
        eprintln!("{}: smallest nonzero eigenvalue / largest = {:.3e}", e.name(), eig[3] / max);
    }
}

// ---------------------------------------------------------------------------------------
// 3. Shape functions.

/// The j-th derivative of DOF i's shape function at node n is 1 for DOF i itself and 0 at
/// every other DOF of the same field; in the other field DOF i's function is identically 0.
#[test]
fn shape_functions_meet_their_nodal_conditions() {
    for e in elements() {
        let sf = &e.shape;
        for (i, di) in e.dofs.iter().enumerate() {
            let (own, other) = match di.field {
                Field::U => (&sf.n_u[i], &sf.n_w[i]),
                Field::W => (&sf.n_w[i], &sf.n_u[i]),
            };
            assert!(other.is_zero(), "{}: shape function of {} leaks into the other field", e.name(), di.label());
            for (j, dj) in e.dofs.iter().enumerate().filter(|(_, d)| d.field == di.field) {
                let got = at_node(&d_dx(own, dj.derivative), dj.node);
                let want = if i == j { Poly::one() } else { Poly::zero() };
                assert_eq!(got, want, "{}: shape function of {} at condition {}", e.name(), di.label(), dj.label());
            }
        }
    }
}

/// Interpolation is complete: N·s reproduces every polynomial up to the element's degree
/// (2k+1 for w, 2k_a+1 for u), which is what makes the rigid-body and patch tests hold.
#[test]
fn shape_functions_reproduce_polynomials_up_to_their_degree() {
    for e in elements() {
        let (k, a) = (e.spec.continuity, e.spec.axial_continuity);
        let combine = |n: &[Poly], s: &Matrix| n.iter().zip(s.entries()).fold(Poly::zero(), |acc, (n, s)| acc.add(&n.mul(s)));
        for p in 0..=2 * k + 1 {
            let s = nodal_vector(e, &Poly::zero(), &x_pow(p));
            assert_eq!(combine(&e.shape.n_w, &s), x_pow(p), "{}: w = x^{p}", e.name());
        }
        for q in 0..=2 * a + 1 {
            let s = nodal_vector(e, &x_pow(q), &Poly::zero());
            assert_eq!(combine(&e.shape.n_u, &s), x_pow(q), "{}: u = x^{q}", e.name());
        }
    }
}

// ---------------------------------------------------------------------------------------
// 4. Integrals against Gauss–Legendre quadrature.

/// P_n(x) and P_n'(x) by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 1..n {
        let p2 = ((2 * k + 1) as f64 * x * p1 - k as f64 * p0) / (k + 1) as f64;
        p0 = p1;
        p1 = p2;
    }
    if n == 0 {
        return (1.0, 0.0);
    }
    (p1, n as f64 * (x * p1 - p0) / (x * x - 1.0))
}

/// The n-point Gauss–Legendre rule on [−1, 1] (exact to degree 2n − 1): nodes are the
/// roots of P_n by Newton's method from Tricomi's estimate, weights 2/((1 − x²)P_n'(x)²).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            for _ in 0..100 {
                let (p, dp) = legendre(n, x);
                let step = p / dp;
                x -= step;
                if step.abs() <= 1e-16 {
                    break;
                }
            }
            let (_, dp) = legendre(n, x);
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// The rule mapped to [0, L].
fn gauss_on(n: usize, l: f64) -> Vec<(f64, f64)> {
    gauss_legendre(n).into_iter().map(|(x, w)| (0.5 * l * (1.0 + x), 0.5 * l * w)).collect()
}

/// The quadrature must be right before it can judge anything else.
#[test]
fn gauss_legendre_rule_is_exact_to_degree_two_n_minus_one() {
    for n in [1, 2, 5, 10, 16] {
        let rule = gauss_legendre(n);
        for j in 0..=2 * n as i32 {
            let got: f64 = rule.iter().map(|(x, w)| w * x.powi(j)).sum();
            let want = if j % 2 == 0 { 2.0 / (j + 1) as f64 } else { 0.0 };
            if j < 2 * n as i32 {
                assert!((got - want).abs() <= 4e-16 * n as f64, "n = {n}: x^{j}: {got} vs {want}");
            } else {
                // Degree 2n is beyond the rule: the error is visibly nonzero.
                assert!((got - want).abs() > 1e-12, "n = {n}: x^{j} integrated exactly, rule is not n-point");
            }
        }
    }
}

/// The value of a polynomial in x, L, EA, EI (the only symbols of shape functions and
/// integrals).
fn eval_at(p: &Poly, x: f64, l: f64, ea: f64, ei: f64) -> f64 {
    p.eval(|var| match var {
        Var::X => x,
        Var::L => l,
        Var::EA => ea,
        Var::EI => ei,
        other => panic!("unexpected {other:?}"),
    })
}

/// An f64 as the exact rational it is (mantissa · 2^exponent).
fn exact_value(x: f64) -> Poly {
    assert!(x.is_finite());
    if x == 0.0 {
        return Poly::zero();
    }
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let fraction = (bits & ((1u64 << 52) - 1)) as i64;
    let (mantissa, exponent) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1i64 << 52), biased - 1075)
    };
    let two = Poly::int(2).pow(exponent.unsigned_abs());
    let magnitude = if exponent >= 0 {
        Poly::int(mantissa).mul(&two)
    } else {
        Poly::int(mantissa).div(&two).unwrap()
    };
    if x < 0.0 {
        magnitude.neg()
    } else {
        magnitude
    }
}

/// A polynomial in x and L evaluated exactly at the f64 values given and rounded once.
///
/// `Poly::eval` sums the monomials in f64, and the Hermite functions of high order cancel
/// heavily in the monomial basis (coefficients in the thousands for k = 4): that alone
/// costs ~2e-13 of an entry of K2, the size of the tolerance. Exact evaluation at the
/// quadrature nodes leaves only the quadrature's own f64 rounding, ~1e-16 of the largest
/// entry, so the check can see a wrong integral to 1e-13.
fn eval_rounded_once(p: &Poly, x: f64, l: f64) -> f64 {
    let exact = p
        .substitute(Var::X, &exact_value(x))
        .and_then(|p| p.substitute(Var::L, &exact_value(l)))
        .expect("L is a nonzero single term");
    ked_codegen::poly::rational_to_f64(&exact.as_constant().expect("only x and L in a shape function"))
}

fn x_degree(ps: &[Poly]) -> u32 {
    ps.iter().flat_map(|p| p.terms().map(|(m, _)| m.exponent(Var::X))).max().unwrap_or(0).max(0) as u32
}

/// Quadrature of ∫₀ᴸ weight(x)·fᵢ(x)·gⱼ(x) dx (g = None for a vector ∫ weight·fᵢ).
fn quad_matrix(rule: &[(f64, f64)], f: &[Vec<f64>], g: Option<&[Vec<f64>]>, weight: impl Fn(f64) -> f64, scale: f64) -> Vec<f64> {
    let n = f[0].len();
    let cols = if g.is_some() { n } else { 1 };
    let mut out = vec![0.0; n * cols];
    for (q, &(x, w)) in rule.iter().enumerate() {
        let wq = w * weight(x) * scale;
        for i in 0..n {
            for j in 0..cols {
                let gj = g.map_or(1.0, |g| g[q][j]);
                out[i * cols + j] += wq * f[q][i] * gj;
            }
        }
    }
    out
}

/// Every integral of App. B and D (E, B, A, G, M, N, L, K1, K2) evaluated from its exact form
/// agrees with Gauss–Legendre quadrature of the numerically evaluated shape functions, to
/// 1e-13 of the object's largest entry, for L over 2.6 decades.
#[test]
fn integrals_agree_with_gauss_legendre_quadrature() {
    let (ea, ei) = (2.1, 0.7);
    let mut worst: f64 = 0.0;
    for e in elements() {
        let sf = &e.shape;
        let (nu_x, nw_xx) = (dx(&sf.n_u, 1), dx(&sf.n_w, 2));
        // Products of two shape functions times x: degree 2·deg + 1, exact with deg + 1 points.
        let points = x_degree(&sf.n_u).max(x_degree(&sf.n_w)) as usize + 1;
        for l in [0.05, 0.3, 1.0, 1.3, 4.7, 20.0] {
            let rule = gauss_on(points, l);
            let at = |ps: &[Poly]| -> Vec<Vec<f64>> { rule.iter().map(|&(x, _)| ps.iter().map(|p| eval_rounded_once(p, x, l)).collect()).collect() };
            let (nu, nw, nu1, nw2) = (at(&sf.n_u), at(&sf.n_w), at(&nu_x), at(&nw_xx));
            let one = |_: f64| 1.0;
            let ident = |x: f64| x;
            let i = &e.integrals;
            let cases: [(&str, &Matrix, Vec<f64>); 9] = [
                ("E", &i.e, quad_matrix(&rule, &nu, None, one, 1.0)),
                ("B", &i.b, quad_matrix(&rule, &nu, Some(&nu), one, 1.0)),
                ("A", &i.a, quad_matrix(&rule, &nu, Some(&nw), one, 1.0)),
                ("G", &i.g, quad_matrix(&rule, &nw, None, one, 1.0)),
                ("M", &i.m, quad_matrix(&rule, &nw, Some(&nw), one, 1.0)),
                ("N", &i.n, quad_matrix(&rule, &nu, None, ident, 1.0)),
                ("L", &i.l, quad_matrix(&rule, &nw, None, ident, 1.0)),
                ("K1", &i.k_axial, quad_matrix(&rule, &nu1, Some(&nu1), one, ea)),
                ("K2", &i.k_bending, quad_matrix(&rule, &nw2, Some(&nw2), one, ei)),
            ];
            for (key, exact, numeric) in cases {
                let exact: Vec<f64> = exact.entries().iter().map(|p| eval_at(p, 0.0, l, ea, ei)).collect();
                assert_eq!(exact.len(), numeric.len(), "{key}");
                let scale = exact.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                assert!(scale > 0.0, "{}: {key} is zero", e.name());
                let err = exact.iter().zip(&numeric).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale;
                worst = worst.max(err);
                assert!(
                    err <= 1e-13,
                    "{}: {key} at L = {l}: quadrature differs by {err:.2e} of its largest entry",
                    e.name()
                );
            }
        }
    }
    eprintln!("largest relative quadrature difference: {worst:.3e}");
}

// ---------------------------------------------------------------------------------------
// 5. The cubic element is the textbook Euler–Bernoulli beam and bar.

/// Consistent mass of the Euler–Bernoulli beam, DOFs (w₁, θ₁, w₂, θ₂).
const BEAM_MASS: [[&str; 4]; 4] = [
    ["156*m*L/420", "22*m*L^2/420", "54*m*L/420", "-13*m*L^2/420"],
    ["22*m*L^2/420", "4*m*L^3/420", "13*m*L^2/420", "-3*m*L^3/420"],
    ["54*m*L/420", "13*m*L^2/420", "156*m*L/420", "-22*m*L^2/420"],
    ["-13*m*L^2/420", "-3*m*L^3/420", "-22*m*L^2/420", "4*m*L^3/420"],
];
const BEAM_STIFFNESS: [[&str; 4]; 4] = [
    ["12*EI/L^3", "6*EI*L/L^3", "-12*EI/L^3", "6*EI*L/L^3"],
    ["6*EI*L/L^3", "4*EI*L^2/L^3", "-6*EI*L/L^3", "2*EI*L^2/L^3"],
    ["-12*EI/L^3", "-6*EI*L/L^3", "12*EI/L^3", "-6*EI*L/L^3"],
    ["6*EI*L/L^3", "2*EI*L^2/L^3", "-6*EI*L/L^3", "4*EI*L^2/L^3"],
];
/// Consistent mass and stiffness of the linear bar, DOFs (u₁, u₂).
const BAR_MASS: [[&str; 2]; 2] = [["2*m*L/6", "1*m*L/6"], ["1*m*L/6", "2*m*L/6"]];
const BAR_STIFFNESS: [[&str; 2]; 2] = [["EA/L", "-EA/L"], ["-EA/L", "EA/L"]];

/// The textbook bar and beam blocks placed at the cubic element's DOFs (found from the DOF
/// list, not assumed), zero between u and w.
fn textbook(e: &Element, bar: &[[&str; 2]; 2], beam: &[[&str; 4]; 4]) -> Matrix {
    let find = |field, node, derivative| {
        e.dofs
            .iter()
            .position(|d| d.field == field && d.node == node && d.derivative == derivative)
            .unwrap()
    };
    let u = [find(Field::U, 0, 0), find(Field::U, 1, 0)];
    let w = [find(Field::W, 0, 0), find(Field::W, 0, 1), find(Field::W, 1, 0), find(Field::W, 1, 1)];
    let mut out = Matrix::zeros(e.dofs.len(), e.dofs.len());
    let p = |s: &str| parse(s).unwrap_or_else(|err| panic!("{s}: {err}"));
    for (a, &i) in u.iter().enumerate() {
        for (b, &j) in u.iter().enumerate() {
            out.set(i, j, p(bar[a][b]));
        }
    }
    for (a, &i) in w.iter().enumerate() {
        for (b, &j) in w.iter().enumerate() {
            out.set(i, j, p(beam[a][b]));
        }
    }
    out
}

#[test]
fn cubic_mass_matrix_is_textbook_consistent_mass() {
    let e = element(1, 0);
    assert_eq!(e.dofs.len(), 6);
    assert_matrix_eq(e, "M_D vs textbook mass", &e.eom.mass, &textbook(e, &BAR_MASS, &BEAM_MASS));
}

#[test]
fn cubic_stiffness_matrix_is_textbook_stiffness() {
    let e = element(1, 0);
    assert_matrix_eq(e, "K vs textbook stiffness", &e.integrals.k, &textbook(e, &BAR_STIFFNESS, &BEAM_STIFFNESS));
}

// ---------------------------------------------------------------------------------------
// 6. The equation of motion against Lagrange's equations computed numerically.
//
// The exact equation lives in the element frame, with the rigid motion given by θ̇, θ̈ and
// the frame components (ẋ₁, ẏ₁) of node 1's velocity and their rates. The check below
// shares none of that: it prescribes the rigid motion in the fixed frame as Taylor
// polynomials in t (node-1 position R₁(t), angle θ(t), including a θ''' the equation must
// not depend on), places each material point at R₁ + rot θ·(x + u, w), computes
//
//   T(s, ṡ, t) = ½ m ∫ |∂R/∂t + ∂R/∂s·ṡ|² dx,   V(s, t) = ½EA∫u'² + ½EI∫w''² − m∫g·R dx
//
// by Gauss quadrature, and forms d/dt ∂T/∂ṡ − ∂T/∂s + ∂V/∂s by finite differences along
// s(t) = s₀ + ṡ₀t + s̈₀t²/2. That must equal M_D s̈ + G ṡ + K_D s − Q − Q_gravity, with the
// frame quantities derived from the fixed-frame motion: (ẋ₁, ẏ₁) = rot(−θ)·Ṙ₁, their rates
// by finite differences in t, and (a_x1, a_y1) = rot(−θ)·R̈₁ for the acceleration form.
//
// Tolerance: T and V are exactly quadratic in s and ṡ, so the central differences in s and
// ṡ (step 1) carry rounding only (~1e-16 of T). The five-point time derivative with
// h = 1e-3 has truncation error ~h⁴/30·|p⁽⁵⁾|, with p⁽⁵⁾ up to ~θ̇⁵|p| ≈ 1e2|p| here, so
// ~1e-12, and rounding ~1e-16/h ≈ 1e-13. The largest difference seen is 6e-12 (printed),
// and it is the truncation: it grows as h⁴ (×260 at h = 4e-3). In the rates form the
// finite-difference rates ẍ₁, ÿ₁ carry the same truncation and cancel part of it. 1e-9
// leaves a margin of over 100 and is still sharp: a wrong sign, factor or missing term
// anywhere gives an O(1) difference, and an error of 1e-6 in ẍ₁ alone shows as 2e-7.
// Each physical part of the equation is also required to be at least 1e-4 of the largest
// in the draw, so that none goes unchecked.

/// A small deterministic generator (xorshift64*), so that failures are reproducible.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        lo + (hi - lo) * (r as f64 / (1u64 << 53) as f64)
    }
}

/// Σ c_k t^k / k! and its t-derivative.
fn taylor(c: &[f64], t: f64) -> f64 {
    let mut term = 1.0;
    let mut sum = 0.0;
    for (k, ck) in c.iter().enumerate() {
        if k > 0 {
            term *= t / k as f64;
        }
        sum += ck * term;
    }
    sum
}

fn taylor_rate(c: &[f64], t: f64) -> f64 {
    taylor(&c[1..], t)
}

fn rot(th: f64, p: [f64; 2]) -> [f64; 2] {
    let (s, c) = th.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// Five-point central derivative at 0.
fn d_dt(f: impl Fn(f64) -> f64, h: f64) -> f64 {
    (f(-2.0 * h) - 8.0 * f(-h) + 8.0 * f(h) - f(2.0 * h)) / (12.0 * h)
}

/// ∂f/∂aᵢ by a central difference of step 1: exact, up to rounding, for a quadratic f.
fn partial(f: impl Fn(&[f64]) -> f64, a: &[f64], i: usize) -> f64 {
    let (mut up, mut down) = (a.to_vec(), a.to_vec());
    up[i] += 1.0;
    down[i] -= 1.0;
    (f(&up) - f(&down)) / 2.0
}

/// A beam in the fixed frame, with shape functions tabulated at quadrature points.
struct Beam {
    m: f64,
    l: f64,
    ea: f64,
    ei: f64,
    gravity: [f64; 2],
    /// Taylor coefficients at t = 0 of θ and of the two components of R₁.
    theta: [f64; 4],
    r1: [[f64; 4]; 2],
    rule: Vec<(f64, f64)>,
    nu: Vec<Vec<f64>>,
    nw: Vec<Vec<f64>>,
    nu_x: Vec<Vec<f64>>,
    nw_xx: Vec<Vec<f64>>,
}

impl Beam {
    fn node1_velocity(&self, t: f64) -> [f64; 2] {
        [taylor_rate(&self.r1[0], t), taylor_rate(&self.r1[1], t)]
    }

    fn kinetic(&self, s: &[f64], s_dot: &[f64], t: f64) -> f64 {
        let th = taylor(&self.theta, t);
        let om = taylor_rate(&self.theta, t);
        let v1 = self.node1_velocity(t);
        let mut sum = 0.0;
        for (q, &(x, w)) in self.rule.iter().enumerate() {
            // Position relative to node 1, rotated to the fixed frame; its rate at fixed s
            // is θ̇·J·(that), J the quarter turn; the elastic rate adds rot θ·(u̇, ẇ).
            let p = rot(th, [x + dot(&self.nu[q], s), dot(&self.nw[q], s)]);
            let e = rot(th, [dot(&self.nu[q], s_dot), dot(&self.nw[q], s_dot)]);
            let vel = [v1[0] - om * p[1] + e[0], v1[1] + om * p[0] + e[1]];
            sum += w * (vel[0] * vel[0] + vel[1] * vel[1]);
        }
        0.5 * self.m * sum
    }

    fn potential(&self, s: &[f64], t: f64) -> f64 {
        let th = taylor(&self.theta, t);
        let r1 = [taylor(&self.r1[0], t), taylor(&self.r1[1], t)];
        let mut sum = 0.0;
        for (q, &(x, w)) in self.rule.iter().enumerate() {
            let (ux, wxx) = (dot(&self.nu_x[q], s), dot(&self.nw_xx[q], s));
            let p = rot(th, [x + dot(&self.nu[q], s), dot(&self.nw[q], s)]);
            let r = [r1[0] + p[0], r1[1] + p[1]];
            let g_dot_r = self.gravity[0] * r[0] + self.gravity[1] * r[1];
            sum += w * (0.5 * self.ea * ux * ux + 0.5 * self.ei * wxx * wxx - self.m * g_dot_r);
        }
        sum
    }

    /// Frame components (ẋ₁, ẏ₁) of node 1's velocity at t.
    fn frame_velocity(&self, t: f64) -> [f64; 2] {
        rot(-taylor(&self.theta, t), self.node1_velocity(t))
    }
}

/// One draw: the numerical Lagrange residual against the exact one (Q in rates or in the
/// acceleration form); returns their largest difference relative to the largest part.
fn lagrange_check(e: &Element, seed: u64, acceleration_form: bool) -> f64 {
    let mut rng = Rng(seed);
    let n = e.dofs.len();
    let (l, m) = (rng.uniform(0.6, 1.6), rng.uniform(0.5, 2.0));
    let (ea, ei) = (rng.uniform(1.0, 4.0), rng.uniform(0.5, 2.0));
    let mut u = || rng.uniform(-2.0, 2.0);
    let (gravity, mut theta) = ([u(), u()], [u(), u(), u(), u()]);
    // θ̇ and θ̈ away from zero, so that the centrifugal and tangential parts are present.
    for r in &mut theta[1..3] {
        *r = r.signum() * (0.5 + r.abs());
    }
    let r1 = [[u(), u(), u(), u()], [u(), u(), u(), u()]];
    let sf = &e.shape;
    // Two points more than exactness needs for T (degree 2·deg in x).
    let rule = gauss_on(x_degree(&sf.n_u).max(x_degree(&sf.n_w)) as usize + 2, l);
    let tab = |ps: &[Poly]| -> Vec<Vec<f64>> { rule.iter().map(|&(x, _)| ps.iter().map(|p| eval_at(p, x, l, ea, ei)).collect()).collect() };
    let beam = Beam {
        m,
        l,
        ea,
        ei,
        gravity,
        theta,
        r1,
        nu: tab(&sf.n_u),
        nw: tab(&sf.n_w),
        nu_x: tab(&dx(&sf.n_u, 1)),
        nw_xx: tab(&dx(&sf.n_w, 2)),
        rule: rule.clone(),
    };
    // Higher-derivative DOFs scale like L^-j; keep each one's contribution O(0.1).
    let scaled = |rng: &mut Rng, amp: f64| -> Vec<f64> { e.dofs.iter().map(|d| amp * rng.uniform(-1.0, 1.0) / beam.l.powi(d.derivative as i32)).collect() };
    let (s0, s1, s2) = (scaled(&mut rng, 0.1), scaled(&mut rng, 0.3), scaled(&mut rng, 1.0));

    // Numerical Lagrange residual at t = 0.
    let h = 1e-3;
    let s_at = |t: f64| -> Vec<f64> { (0..n).map(|i| s0[i] + s1[i] * t + 0.5 * s2[i] * t * t).collect() };
    let sd_at = |t: f64| -> Vec<f64> { (0..n).map(|i| s1[i] + s2[i] * t).collect() };
    let numeric: Vec<f64> = (0..n)
        .map(|i| {
            let momentum = |t: f64| partial(|sd| beam.kinetic(&s_at(t), sd, t), &sd_at(t), i);
            d_dt(momentum, h) - partial(|s| beam.kinetic(s, &s1, 0.0), &s0, i) + partial(|s| beam.potential(s, 0.0), &s0, i)
        })
        .collect();

    // The exact equation, evaluated with frame quantities derived from the same motion.
    let th0 = beam.theta[0];
    let vel = beam.frame_velocity(0.0);
    let rate = [d_dt(|t| beam.frame_velocity(t)[0], h), d_dt(|t| beam.frame_velocity(t)[1], h)];
    let accel = rot(-th0, [beam.r1[0][2], beam.r1[1][2]]);
    let value = |var: Var| match var {
        Var::M => beam.m,
        Var::L => beam.l,
        Var::EA => beam.ea,
        Var::EI => beam.ei,
        Var::ThetaDot => beam.theta[1],
        Var::ThetaDDot => beam.theta[2],
        Var::X1Dot => vel[0],
        Var::Y1Dot => vel[1],
        Var::X1DDot => rate[0],
        Var::Y1DDot => rate[1],
        Var::Ax1 => accel[0],
        Var::Ay1 => accel[1],
        Var::C => th0.cos(),
        Var::S => th0.sin(),
        Var::GravityX => beam.gravity[0],
        Var::GravityY => beam.gravity[1],
        Var::X1 => beam.r1[0][0],
        Var::Y1 => beam.r1[1][0],
        other => panic!("unexpected {other:?} in the equations of motion"),
    };
    let apply = |mx: &Matrix, s: &[f64]| -> Vec<f64> { (0..n).map(|i| (0..n).map(|j| mx.get(i, j).eval(value) * s[j]).sum()).collect() };
    let column = |mx: &Matrix| -> Vec<f64> { mx.entries().iter().map(|p| p.eval(value)).collect() };
    let (td, tdd) = (beam.theta[1], beam.theta[2]);
    let load = if acceleration_form { &e.load_accel } else { &e.eom.load };
    let parts: [(&str, Vec<f64>); 7] = [
        ("inertia M_D s''", apply(&e.eom.mass, &s2)),
        ("gyroscopic G s'", apply(&e.eom.gyroscopic, &s1)),
        ("elastic K s", apply(&e.integrals.k, &s0)),
        ("centrifugal", apply(&e.centrifugal, &s0).iter().map(|x| td * td * x).collect()),
        ("tangential", apply(&e.tangential, &s0).iter().map(|x| tdd * x).collect()),
        ("-Q", column(load).iter().map(|x| -x).collect()),
        ("-Q_gravity", column(&e.eom.gravity_load).iter().map(|x| -x).collect()),
    ];
    let norm = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale = parts.iter().map(|(_, p)| norm(p)).fold(0.0, f64::max);
    for (name, p) in &parts {
        assert!(norm(p) > 1e-4 * scale, "{}: seed {seed}: part {name} is negligible in this draw", e.name());
    }
    // The whole equation as the runtime uses it: K_D itself, not its parts.
    let (mass, gyro, kd) = (apply(&e.eom.mass, &s2), apply(&e.eom.gyroscopic, &s1), apply(&e.eom.dynamic_stiffness, &s0));
    let (q, qg) = (column(load), column(&e.eom.gravity_load));
    let exact: Vec<f64> = (0..n).map(|i| mass[i] + gyro[i] + kd[i] - q[i] - qg[i]).collect();
    let err = (0..n).map(|i| (exact[i] - numeric[i]).abs()).fold(0.0, f64::max) / scale;
    assert!(
        err <= 1e-9,
        "{}: seed {seed}: exact residual {exact:?}\nnumerical Lagrange residual {numeric:?}\nrelative difference {err:.2e}",
        e.name()
    );
    let smallest = parts.iter().map(|(_, p)| norm(p)).fold(f64::INFINITY, f64::min);
    eprintln!(
        "{}: seed {seed}: difference {err:.2e} of the largest part; smallest part {:.1e} of it",
        e.name(),
        smallest / scale
    );
    err
}

#[test]
fn equations_of_motion_match_numerical_lagrange_equations() {
    let mut worst: f64 = 0.0;
    for e in elements() {
        for seed in 1..=4u64 {
            worst = worst.max(lagrange_check(e, seed * 7919 + e.dofs.len() as u64, false));
        }
    }
    eprintln!("largest relative difference from the numerical Lagrange residual: {worst:.3e}");
}

/// The same with Q in the acceleration form (a_x1, a_y1 the frame components of node 1's
/// true acceleration), which the runtime feeds from rigid kinematics.
#[test]
fn acceleration_form_load_matches_numerical_lagrange_equations() {
    let mut worst: f64 = 0.0;
    for e in elements() {
        for seed in 1..=4u64 {
            worst = worst.max(lagrange_check(e, seed * 104_729 + e.dofs.len() as u64, true));
        }
    }
    eprintln!("largest relative difference (acceleration form): {worst:.3e}");
}

//! Checks of a model before it runs: can the linkage turn through whole revolutions (the run
//! is measured in them), and does a link without geometric stiffening spin so fast that the
//! linear formulation stops being trustworthy.
//!
//! Users: [`crate::simulate::System::new`] refuses a linkage that cannot turn;
//! [`crate::simulate::check_stiffness`] explains a negative stiffness mode by the spin; `ked
//! run` turns [`spin_warnings`] into warnings on stderr and in `summary.json`.

use std::f64::consts::PI;

use crate::kinematics::{AnyMechanism, CrankState, FourBar, KinematicsError, LinkState, Mechanism, DEAD_CENTRE_TOL};
use crate::simulate::{RunError, System};

/// Whether the crank of `mechanism` can be driven through a whole revolution on its branch.
///
/// For a four-bar this is decided in closed form, not by sampling (a sample can step over a
/// narrow forbidden band, or over the single angle of a change-point linkage's dead centre).
/// With the diagonal f = |QA|, f² = a² + d² − 2ad cos θ₁ runs monotonically from (a − d)² at
/// θ₁ = 0 to (a + d)² at θ₁ = π; the loop closes regularly where
/// sin²μ = H/4b²c² ≥ tol² (H = 16·area(ABQ)², the kinematics' own test, [`DEAD_CENTRE_TOL`]),
/// and H is a concave quadratic in f², so over a revolution sin²μ is smallest at θ₁ = 0 or π.
/// Where it is too small the crank angles that fail follow from the two roots of
/// H(f²) = 4b²c²·tol², f² = b² + c² ∓ 2bc √(1 − tol²).
///
/// Errors: [`KinematicsError::DeadCentre`] at θ₁ = 0 or 180° when the loop folds flat there
/// (a change-point linkage, or one within the tolerance of it), [`RunError::CannotTurn`] with
/// the band of crank angles where it does not close.
pub fn full_turn(mechanism: &AnyMechanism) -> Result<(), RunError> {
    let fb = match mechanism {
        AnyMechanism::FourBar(fb) => fb,
        AnyMechanism::SliderCrank(sc) => return slider_crank_turn(sc, mechanism.geometry()),
        // A driven link turns freely.
        AnyMechanism::DrivenLink(_) => return Ok(()),
    };
    let l = fb.lengths();
    // In units of the longest link: the squares and products below overflow for a linkage of
    // 1e100 m (it was said not to turn "from 180.000 to 180.000 deg"); the angles do not change.
    let scale = l.crank.max(l.coupler).max(l.rocker).max(l.ground);
    let (a, b, c, d) = (l.crank / scale, l.coupler / scale, l.rocker / scale, l.ground / scale);
    let sin2 = |f2: f64| {
        let f = f2.sqrt();
        (b + c + f) * (b + c - f) * (f + b - c) * (f - b + c) / (4.0 * b * b * c * c)
    };
    let tol2 = DEAD_CENTRE_TOL * DEAD_CENTRE_TOL;
    let (f2_min, f2_max) = ((a - d).powi(2), (a + d).powi(2));
    let root = 2.0 * b * c * (1.0 - tol2).sqrt();
    let (f2_lo, f2_hi) = (b * b + c * c - root, b * b + c * c + root);
    let geometry = mechanism.geometry();
    if f2_max < f2_lo || f2_min > f2_hi {
        return Err(RunError::CannotTurn {
            geometry,
            from_deg: 0.0,
            to_deg: 360.0,
        });
    }
    // The crank angle in [0, π] at which f² takes a value.
    let angle_deg = |f2: f64| ((a * a + d * d - f2) / (2.0 * a * d)).clamp(-1.0, 1.0).acos().to_degrees();
    for (f2_end, end_deg, outside) in [(f2_max, 180.0, f2_max > f2_hi), (f2_min, 0.0, f2_min < f2_lo)] {
        let s2 = sin2(f2_end);
        if s2 >= tol2 {
            continue;
        }
        if s2 > -tol2 {
            // The loop closes at the end itself, folded flat: a dead centre.
            return Err(RunError::Kinematics(KinematicsError::DeadCentre {
                geometry,
                angle_deg: end_deg,
                sin_mu: s2.max(0.0).sqrt(),
            }));
        }
        debug_assert!(outside);
        let limit = angle_deg(if end_deg == 0.0 { f2_lo } else { f2_hi });
        let (from_deg, to_deg) = if end_deg == 0.0 { (-limit, limit) } else { (limit, 360.0 - limit) };
        return Err(RunError::CannotTurn { geometry, from_deg, to_deg });
    }
    Ok(())
}

/// The slider-crank's [`full_turn`], in closed form: with q = e − a sin θ the rod closes where
/// cos²θ₂ = (b − q)(b + q)/b² ≥ tol² (the kinematics' own test), and |q| is largest, a + |e|,
/// at θ = 270° (e ≥ 0) or 90° (e < 0); the crank turns fully iff a + |e| < b (within the
/// tolerance). The band where the loop does not close: |e − a sin θ| > b√(1 − tol²).
fn slider_crank_turn(sc: &crate::kinematics::SliderCrank, geometry: crate::kinematics::Geometry) -> Result<(), RunError> {
    let l = sc.lengths();
    let scale = l.crank.max(l.rod).max(l.offset.abs());
    let (a, b, e) = (l.crank / scale, l.rod / scale, l.offset / scale);
    let tol2 = DEAD_CENTRE_TOL * DEAD_CENTRE_TOL;
    let q_max = a + e.abs();
    let cos2 = (b - q_max) * (b + q_max) / (b * b);
    if cos2 >= tol2 {
        debug_assert!(sc.crank_rotates_fully());
        return Ok(());
    }
    if cos2 > -tol2 {
        return Err(RunError::Kinematics(KinematicsError::DeadCentre {
            geometry,
            angle_deg: if e >= 0.0 { 270.0 } else { 90.0 },
            sin_mu: cos2.max(0.0).sqrt(),
        }));
    }
    // The band where q goes past ±b√(1 − tol²) on the side of the worst angle: for e ≥ 0,
    // q > reach ⇔ sin θ < s = (e − reach)/a, θ ∈ (180° − asin s, 360° + asin s); for e < 0,
    // q < −reach ⇔ sin θ > s = (e + reach)/a, θ ∈ (asin s, 180° − asin s).
    let reach = b * (1.0 - tol2).sqrt();
    let s = if e >= 0.0 { (e - reach) / a } else { (e + reach) / a };
    if s.abs() >= 1.0 {
        return Err(RunError::CannotTurn {
            geometry,
            from_deg: 0.0,
            to_deg: 360.0,
        });
    }
    let asin = s.asin().to_degrees();
    let (from_deg, to_deg) = if e >= 0.0 { (180.0 - asin, 360.0 + asin) } else { (asin, 180.0 - asin) };
    Err(RunError::CannotTurn { geometry, from_deg, to_deg })
}

/// Warnings before a run, from the scene alone: average-acceleration Newmark without damping.
///
/// Why: Newmark's average acceleration is unconditionally stable for constant M, C and K. The
/// elastic equations here are written in global axes, where a link's M, C and K turn with it:
/// they vary in time even at a constant speed. For the highest modes of a fine mesh (ω h ≫ 1)
/// the trapezoidal rule's energy balance then fails by terms in the rotation per step θ̇h, and
/// those modes grow. Measured on Kane's spin-up beam (`runtime/scenes/kane-spin-up.toml`,
/// `ked transient --duration 30`): 4 elements stay bounded at 3.6°; 8 elements diverge at
/// 3.6° (t = 16.1 s) and also at constant speed (t = 3.1 s, where the motion in the rotating
/// frame is time-invariant and bounded), are bounded at 1.8° and 0.9° of spin-up, and at
/// 0.6 rad/s with the same time step; 16 elements diverge at 3.6° and 1.8° and are bounded
/// at 0.9°; condensing the axial DOFs does not help (it is bending), dropping the frame-rate
/// terms makes it worse (t = 0.84 s), Rayleigh β = 1e-4 only delays it, and generalized-α
/// (ρ∞ = 0.9), which damps the highest modes, stays bounded in every case.
pub fn pre_run_warnings(scene: &crate::scene::Scene) -> Vec<String> {
    let mut warnings = Vec::new();
    let (alpha, beta) = scene.effects.rayleigh();
    if scene.integrator.method == "newmark" && alpha == 0.0 && beta == 0.0 {
        warnings.push(
            "Newmark average acceleration without damping: on links that turn, its highest modes can grow (the equations in \
             global axes vary in time; a fine mesh at a large step diverges), and ked then stops the run as diverged; \
             method = \"generalized-alpha\" or a smaller integrator.step_deg avoids it"
                .to_string(),
        );
    }
    warnings
}

/// The elastic deflection / link length up to which ked's linear model with geometric
/// stiffness stays within 1 % of a geometrically exact model's peak strain: measured against
/// the Exudyn reference of the bundled four-bar (`tools/reference/results/compare-ked1.md`,
/// the 1 % crossing interpolated between 0.25 % and 0.91 % deflection, the smaller of the two
/// damping ratios; the test `reference_agreement` derives it from that table). The default of
/// `limits.deflection_fraction`, the small-deformation warning's threshold.
pub const LINEAR_MODEL_DEFLECTION: f64 = 0.0029;

/// Warnings of a finished run, for the binary and library users alike: the spin against the
/// first bending frequency ([`spin_warnings`]), an elastic deflection beyond the scene's
/// `limits.deflection_fraction` ([`LINEAR_MODEL_DEFLECTION`] by default), a strain beyond the
/// material's yield strain.
pub fn run_warnings(scene: &crate::scene::Scene, sys: &System, result: &crate::simulate::RunResult) -> Vec<String> {
    let mut warnings = spin_warnings(sys, scene.drive.speed.0);
    let max_defl = result.samples.iter().map(|s| s.deflection_ratio).fold(0.0, f64::max);
    if max_defl > scene.limits.deflection_fraction {
        warnings.push(format!(
            "the elastic deflection reaches {:.2} % of a link's length (limit {:.2} %): the linear theory assumes small deformations \
             (against a geometrically exact model of the bundled four-bar ked's strains with geometric stiffness stay within 1 % up to {:.2} %, 7 % at 0.9 %, 38 % at 4 %)",
            100.0 * max_defl,
            100.0 * scene.limits.deflection_fraction,
            100.0 * LINEAR_MODEL_DEFLECTION
        ));
    }
    if let Some(yield_strain) = scene.material.yield_strain {
        let peak = result
            .samples
            .iter()
            .flat_map(|s| s.strains.iter().map(|(b, a)| b.abs() + a.abs()))
            .fold(0.0, f64::max);
        if peak > yield_strain {
            warnings.push(format!("the strain reaches {peak:.3e}, above the yield strain {yield_strain:.3e} of the scene"));
        }
    }
    warnings
}

/// The smallest transmission angle min(μ, π − μ) of a four-bar over a revolution, radians
/// (from the same closed form as [`full_turn`]: it is reached at θ₁ = 0 or π).
pub fn min_transmission_angle(fb: &FourBar) -> Result<f64, KinematicsError> {
    let quality = |mu: f64| mu.min(PI - mu);
    Ok(quality(fb.transmission_angle(0.0)?).min(quality(fb.transmission_angle(PI)?)))
}

/// Above this value of (θ̇/ω₁)² a link spins too fast for a formulation without geometric
/// stiffening, and `ked run` warns.
///
/// Why this value: in the rotating frame the linear model softens bending by the centrifugal
/// term −θ̇²M, so that ω₁² becomes ω₁² − θ̇²; the stiffening it leaves out, by the axial force
/// that the centrifugal load sets up, adds about κθ̇² with κ of order one (Southwell's
/// coefficient, 1.19 for a cantilever on a hub of no radius). The model's ω₁² is then in
/// error by about (1 + κ)θ̇², i.e. ω₁ by about 10 % at (θ̇/ω₁)² = 0.1; at (θ̇/ω₁)² ≥ 1 its
/// bending stiffness is negative and its response diverges (Kane, Ryan & Banerjee, J. Guid.
/// Control Dyn. 10:139, 1987), which [`crate::simulate::check_stiffness`] refuses.
pub const SPIN_WARNING_RATIO: f64 = 0.1;

/// How fast one flexible link spins against its first bending frequency.
#[derive(Clone, Debug, PartialEq)]
pub struct Spin {
    pub link: &'static str,
    /// The largest |θ̇| of the link over a revolution, rad/s.
    pub omega: f64,
    /// Its end conditions for bending, e.g. `clamped-free`.
    pub ends: &'static str,
    /// The first eigenvalue λ₁ (of λ⁴ = ω² m L⁴/EI) of a uniform beam with those ends.
    pub lambda: f64,
    /// ω₁ = λ₁² √(EI/mL⁴), rad/s.
    pub first_bending: f64,
    /// (θ̇/ω₁)² = θ̇² m L⁴ / (EI λ₁⁴).
    pub ratio: f64,
}

/// The spin of every flexible link of the model with the crank at `speed` (rad/s), from its
/// rigid kinematics over one revolution (360 crank angles) and the uniform-beam frequency for
/// its end conditions.
///
/// Ends: a pin, or a compliant or free drive, counts as pinned; a crank root held by a rigid
/// drive as clamped; a driven link's tip is free (and its root counted as clamped whatever the
/// drive: that gives the lower frequency, and so the earlier warning).
pub fn spin(sys: &System, speed: f64) -> Vec<Spin> {
    let mut omega = vec![0.0f64; sys.model.links.len()];
    for i in 0..360 {
        let crank = CrankState::new(i as f64 * PI / 180.0, speed, 0.0);
        let Ok(states) = sys.model.mechanism.solve(crank) else { continue };
        for (w, st) in omega.iter_mut().zip(states.iter()) {
            *w = w.max(st.omega.abs());
        }
    }
    spin_of(sys, &omega)
}

/// The spin of every flexible link at one instant of the rigid motion.
pub fn spin_at(sys: &System, states: &[LinkState]) -> Vec<Spin> {
    spin_of(sys, &states.iter().map(|s| s.omega.abs()).collect::<Vec<_>>())
}

fn spin_of(sys: &System, omega: &[f64]) -> Vec<Spin> {
    let model = &sys.model;
    let clamped_root = model.drive_dof.is_none();
    model
        .links
        .iter()
        .enumerate()
        .filter(|(_, link)| !link.rigid)
        .map(|(j, link)| {
            let (ends, lambda) = match (model.links.len(), j) {
                (1, _) => ("clamped-free", 1.875_104_068_711_961),
                (_, 0) if clamped_root => ("clamped-pinned", 3.926_602_312_047_919),
                _ => ("pinned-pinned", PI),
            };
            let first_bending = lambda * lambda * (link.ei / (link.mass_per_length * link.length.powi(4))).sqrt();
            Spin {
                link: link.name,
                omega: omega[j],
                ends,
                lambda,
                first_bending,
                ratio: (omega[j] / first_bending).powi(2),
            }
        })
        .collect()
}

/// A warning for every link without geometric stiffening with (θ̇/ω₁)² ≥
/// [`SPIN_WARNING_RATIO`], the crank at `speed`.
pub fn spin_warnings(sys: &System, speed: f64) -> Vec<String> {
    let stiffened = |name: &str| {
        sys.model
            .links
            .iter()
            .any(|l| l.name == name && l.effects.resolve(&sys.terms).geometric_stiffness)
    };
    spin(sys, speed)
        .into_iter()
        .filter(|s| s.ratio >= SPIN_WARNING_RATIO && !stiffened(s.link))
        .map(|s| {
            format!(
                "the {} link spins at up to {:.3} rad/s, (θ̇/ω₁)² = θ̇²mL⁴/(EI λ₁⁴) = {:.3} with ω₁ = {:.3} rad/s ({}, λ₁ = {:.4}): \
                 without geometric stiffening (effects.geometric_stiffness is off) the linear formulation misses the centrifugal stiffening of \
                 bending, and diverges for (θ̇/ω₁)² ≥ 1 (Kane, Ryan & Banerjee 1987)",
                s.link, s.omega, s.ratio, s.first_bending, s.ends, s.lambda
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{Branch, FourBarLengths, Ground};
    use crate::scene::Scene;

    const INCH: f64 = 0.0254;

    fn fourbar(ground: f64, crank: f64, coupler: f64, rocker: f64) -> AnyMechanism {
        let lengths = FourBarLengths {
            ground: ground * INCH,
            crank: crank * INCH,
            coupler: coupler * INCH,
            rocker: rocker * INCH,
        };
        AnyMechanism::FourBar(FourBar::new(Ground::default(), lengths, Branch::Open).unwrap())
    }

    /// Whether the kinematics solves at a crank angle in degrees.
    fn closes(m: &AnyMechanism, deg: f64) -> bool {
        m.solve(CrankState::new(deg.to_radians(), 1.0, 0.0)).is_ok()
    }

    fn slider_crank(crank: f64, rod: f64, offset: f64) -> AnyMechanism {
        let lengths = crate::kinematics::SliderCrankLengths { crank, rod, offset };
        AnyMechanism::SliderCrank(crate::kinematics::SliderCrank::new(Ground::default(), lengths, Branch::Open).unwrap())
    }

    /// The issue's case: a crank longer than its rod started integrating and failed at 60°.
    /// Now refused before the run, with the four-bar's wording and the band the kinematics
    /// itself fails in.
    #[test]
    fn issue11_a_slider_crank_that_cannot_turn_is_refused_with_its_band() {
        full_turn(&slider_crank(7.0, 10.0, 0.0)).unwrap();
        full_turn(&slider_crank(7.0, 10.0, -2.9)).unwrap();
        for (a, b, e) in [(12.0, 10.0, 0.0), (7.0, 10.0, 4.0), (7.0, 10.0, -4.0), (30.0, 10.0, 5.0)] {
            let m = slider_crank(a, b, e);
            let err = full_turn(&m).unwrap_err();
            let RunError::CannotTurn { from_deg, to_deg, .. } = err else {
                panic!("{err}")
            };
            assert!(err.to_string().contains("cannot turn through a full revolution"), "{err}");
            assert!(from_deg < to_deg && to_deg - from_deg < 360.0, "{from_deg} {to_deg}");
            for edge in [from_deg, to_deg] {
                let inside = if edge == from_deg { edge + 1e-6 } else { edge - 1e-6 };
                assert!(closes(&m, edge - (inside - edge)), "{a} {b} {e}: closes just outside {edge}");
                assert!(!closes(&m, inside), "{a} {b} {e}: fails just inside {edge}");
            }
        }
        assert!(matches!(
            full_turn(&slider_crank(3.0, 10.0, 7.0)),
            Err(RunError::Kinematics(KinematicsError::DeadCentre { .. }))
        ));
        let scene = include_str!("../scenes/slider-crank.toml").replace("crank = \"7 in\"", "crank = \"12 in\"");
        let scene = Scene::parse(&scene, "s").unwrap();
        let e = crate::simulate::System::new(&scene).err().expect("refused").to_string();
        assert!(e.contains("slider-crank") && e.contains("cannot turn"), "{e}");
    }

    /// Was: "does not turn from 180.000 to 180.000 deg" (the squares overflowed).
    #[test]
    fn issue11_a_four_bar_scaled_to_1e100_m_turns_like_the_thesis_one() {
        let l = |x: f64| x * 1e100;
        let lengths = FourBarLengths {
            ground: l(11.0),
            crank: l(7.0),
            coupler: l(10.0),
            rocker: l(12.0),
        };
        full_turn(&AnyMechanism::FourBar(FourBar::new(Ground::default(), lengths, Branch::Open).unwrap())).unwrap();
    }

    #[test]
    fn issue7_the_thesis_four_bar_turns_fully() {
        let m = fourbar(11.0, 7.0, 10.0, 12.0);
        full_turn(&m).unwrap();
        let AnyMechanism::FourBar(fb) = m else { unreachable!() };
        // Ch. IX: 17.76° printed, 18.19° from the dimensions (see kinematics/fourbar.rs).
        assert!((min_transmission_angle(&fb).unwrap().to_degrees() - 18.195).abs() < 1e-3);
    }

    /// A band around θ₁ = π (coupler + rocker too short) and one around θ₁ = 0 (too
    /// different): the limits are those where the kinematics itself stops solving.
    #[test]
    fn issue7_the_band_where_the_loop_does_not_close_is_exact() {
        for (m, inner) in [(fourbar(11.0, 7.0, 2.0, 12.0), false), (fourbar(11.0, 7.0, 10.0, 15.0), true)] {
            let Err(RunError::CannotTurn { from_deg, to_deg, .. }) = full_turn(&m) else {
                panic!("turns")
            };
            assert!(from_deg < to_deg && to_deg - from_deg < 360.0);
            assert_eq!(inner, from_deg < 0.0, "{from_deg} {to_deg}");
            for edge in [from_deg, to_deg] {
                let inside = if edge == from_deg { edge + 1e-6 } else { edge - 1e-6 };
                assert!(closes(&m, edge - (inside - edge)), "closes just outside {edge}");
                assert!(!closes(&m, inside), "fails just inside {edge}");
            }
        }
        // Coupler 2 in: the diagonal f exceeds b + c = 14 in where cos θ₁ < (49 + 121 − 196)/154.
        let Err(RunError::CannotTurn { from_deg, .. }) = full_turn(&fourbar(11.0, 7.0, 2.0, 12.0)) else {
            unreachable!()
        };
        assert!((from_deg - (-26.0f64 / 154.0).acos().to_degrees()).abs() < 1e-9);
    }

    #[test]
    fn issue7_a_change_point_linkage_reports_its_dead_centre() {
        // 7 + 11 = 10 + 8: it folds flat, fully extended, at θ₁ = 180°.
        let err = full_turn(&fourbar(11.0, 7.0, 10.0, 8.0)).unwrap_err();
        let RunError::Kinematics(KinematicsError::DeadCentre { angle_deg, sin_mu, .. }) = err else {
            panic!("{err}")
        };
        assert_eq!(angle_deg, 180.0);
        assert!(sin_mu < DEAD_CENTRE_TOL);
        // Folded over itself at θ₁ = 0 instead: d − a = c − b.
        let err = full_turn(&fourbar(11.0, 7.0, 10.0, 14.0)).unwrap_err();
        assert!(
            matches!(err, RunError::Kinematics(KinematicsError::DeadCentre { angle_deg, .. }) if angle_deg == 0.0),
            "{err}"
        );
        assert!(err.to_string().contains("dead centre at crank angle 0.000000°"), "{err}");
    }

    #[test]
    fn issue7_a_linkage_that_never_closes_says_so() {
        let err = full_turn(&fourbar(40.0, 7.0, 10.0, 12.0)).unwrap_err();
        assert!(err.to_string().contains("cannot be assembled at any crank angle"), "{err}");
    }

    fn spin_up_beam(speed: &str) -> (System, f64) {
        // Kane, Ryan & Banerjee's beam: L = 10 m, EI = 1.4e4 N m², m = 1.2 kg/m.
        let text = format!(
            "[mechanism]\ntype = \"driven-link\"\nlength = 10.0\n[drive]\nspeed = \"{speed}\"\n\
             [material]\ndensity = 3000.0\nyoungs_modulus = 7e10\n\
             [section]\nwidth = 0.005163977794943222\ndepth = 0.07745966692414834\n"
        );
        let scene = Scene::parse(&text, "beam").unwrap();
        (System::new(&scene).unwrap(), scene.drive.speed.0)
    }

    #[test]
    fn issue7_spin_is_measured_against_the_first_bending_frequency() {
        let (sys, speed) = spin_up_beam("1 rad/s");
        let s = &spin(&sys, speed)[0];
        // ω₁ = 1.8751² √(EI/mL⁴) = 3.516 √(14000/12000) rad/s.
        assert!((s.first_bending - 3.516_015 * (14000.0f64 / 12000.0).sqrt()).abs() < 1e-5, "{s:?}");
        assert!((s.omega - 1.0).abs() < 1e-12 && s.ends == "clamped-free");
        assert!(spin_warnings(&sys, speed).is_empty());
        let (sys, speed) = spin_up_beam("3 rad/s");
        let warnings = spin_warnings(&sys, speed);
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].contains("geometric stiffening"), "{}", warnings[0]);
        // With geometric stiffening on there is nothing to warn about.
        let (mut sys, speed) = spin_up_beam("3 rad/s");
        sys.terms.geometric_stiffness = true;
        assert!(spin_warnings(&sys, speed).is_empty());
    }
}

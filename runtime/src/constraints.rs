//! Constraints: axial rigidity (thesis App. E, E.29–E.47, generalised to n elements per
//! link), rigid links, oblique ground guides and the joints' own rows (brackets, sliders on
//! moving guides: [`crate::assembly::JointRow`]), as linear conditions G(t) S = 0 on the
//! global DOFs, eliminated by
//! S = [T] S_r with [T] = [I; −G_D⁻¹ G_I] (E.29).
//!
//! The independent coordinates S_r are a subset of the global DOFs chosen by complete
//! pivoting on G. The thesis picks them once (E.43: q3 = −q4 tan θ₁, singular when the crank
//! is vertical); here the choice is kept while G_D stays well conditioned and is made anew,
//! with the state carried over, when it is not. Like the thesis, the rates of [T] are not
//! carried into the equations (see the `frame-rate terms` of the effects).

use nalgebra::{DMatrix, DVector};

use crate::assembly::{JointRow, Model};
use crate::kinematics::LinkState;

/// One term of a constraint row: `coef · S[dof]`, with `coef` from the link's angle.
#[derive(Clone, Copy, Debug)]
struct Term {
    dof: usize,
    link: usize,
    /// coef = a + b cos θ + c sin θ.
    a: f64,
    b: f64,
    c: f64,
}

/// The constraint rows of a model.
#[derive(Clone, Debug, Default)]
pub struct Constraints {
    rows: Vec<Vec<Term>>,
    /// The joints' rows (brackets, sliders on moving guides), after `rows`: their coefficients
    /// and rates come from [`JointRow::coefficients`].
    joint_rows: Vec<JointRow>,
}

impl Constraints {
    /// Axial rigidity of every element of every flexible link when `axial_rigid`, the
    /// rigid-body conditions of every rigid link, and the normal of every oblique slider guide.
    pub fn new(model: &Model, axial_rigid: bool) -> Constraints {
        let mut rows = Vec::new();
        for link in &model.links {
            let per_node = link.kind.dofs_per_node();
            for el in &model.elements[link.elements.clone()] {
                let j = el.link;
                let (u1, v1, u2, v2) = (el.dofs[0], el.dofs[1], el.dofs[per_node], el.dofs[per_node + 1]);
                let term = |dof: Option<usize>, a: f64, b: f64, c: f64| dof.map(|dof| Term { dof, link: j, a, b, c });
                if axial_rigid || link.rigid {
                    // u(L) − u(0) = 0 with u = U cos θ + V sin θ.
                    rows.push(
                        [
                            term(u2, 0.0, 1.0, 0.0),
                            term(v2, 0.0, 0.0, 1.0),
                            term(u1, 0.0, -1.0, 0.0),
                            term(v1, 0.0, 0.0, -1.0),
                        ]
                        .into_iter()
                        .flatten()
                        .collect(),
                    );
                }
                if link.rigid {
                    // w'(0) = w'(L) = (w(L) − w(0))/l with w = −U sin θ + V cos θ.
                    let inv_l = 1.0 / el.length;
                    for slope in [el.dofs[2], el.dofs[per_node + 2]] {
                        rows.push(
                            [
                                term(slope, 1.0, 0.0, 0.0),
                                term(u2, 0.0, 0.0, inv_l),
                                term(v2, 0.0, -inv_l, 0.0),
                                term(u1, 0.0, 0.0, -inv_l),
                                term(v1, 0.0, inv_l, 0.0),
                            ]
                            .into_iter()
                            .flatten()
                            .collect(),
                        );
                    }
                }
            }
        }
        // A slider on an oblique ground guide: no displacement along the guide's normal.
        for ([u, v], [nx, ny]) in &model.guides {
            rows.push(vec![
                Term {
                    dof: *u,
                    link: 0,
                    a: *nx,
                    b: 0.0,
                    c: 0.0,
                },
                Term {
                    dof: *v,
                    link: 0,
                    a: *ny,
                    b: 0.0,
                    c: 0.0,
                },
            ]);
        }
        rows.retain(|r: &Vec<Term>| !r.is_empty());
        Constraints {
            rows,
            joint_rows: model.joint_rows.clone(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn len(&self) -> usize {
        self.rows.len() + self.joint_rows.len()
    }

    /// G at a configuration, each row scaled to a largest entry of 1 (scaling rows does not
    /// change the conditions, and keeps pivot ratios meaningful across kinds of rows).
    pub fn matrix(&self, n: usize, states: &[LinkState], g: &mut DMatrix<f64>) {
        debug_assert_eq!(g.ncols(), n);
        g.fill(0.0);
        for (r, row) in self.rows.iter().enumerate() {
            for t in row {
                let (s, c) = states[t.link].angle.sin_cos();
                g[(r, t.dof)] += t.a + t.b * c + t.c * s;
            }
        }
        for (k, row) in self.joint_rows.iter().enumerate() {
            row.coefficients(states, |dof, [v, _, _]| g[(self.rows.len() + k, dof)] += v);
        }
        for r in 0..self.len() {
            let scale = g.row(r).amax();
            if scale > 0.0 {
                g.row_mut(r).scale_mut(1.0 / scale);
            }
        }
    }

    /// G, Ġ and G̈ (unscaled) at a configuration: each coefficient a + b cos θ + c sin θ
    /// moves with its link's angle.
    pub fn rates(&self, states: &[LinkState], g: &mut DMatrix<f64>, g1: &mut DMatrix<f64>, g2: &mut DMatrix<f64>) {
        g.fill(0.0);
        g1.fill(0.0);
        g2.fill(0.0);
        for (r, row) in self.rows.iter().enumerate() {
            for t in row {
                let st = &states[t.link];
                let (s, c) = st.angle.sin_cos();
                let d = -t.b * s + t.c * c;
                let dd = -t.b * c - t.c * s;
                g[(r, t.dof)] += t.a + t.b * c + t.c * s;
                g1[(r, t.dof)] += d * st.omega;
                g2[(r, t.dof)] += d * st.alpha + dd * st.omega * st.omega;
            }
        }
        for (k, row) in self.joint_rows.iter().enumerate() {
            let r = self.rows.len() + k;
            row.coefficients(states, |dof, [v, d, dd]| {
                g[(r, dof)] += v;
                g1[(r, dof)] += d;
                g2[(r, dof)] += dd;
            });
        }
    }
}

/// Why the constraint elimination cannot be made or kept.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ReductionError {
    /// A row is a combination of the others: no choice of dependent DOFs solves them.
    #[error("the constraints are dependent (a link is constrained twice)")]
    Dependent,
    /// G_D, the columns of the dependent DOFs, is singular at this configuration (or its
    /// factorisation failed): `rcond` is its reciprocal condition number, 0 when unknown.
    #[error("the constraints are singular here (reciprocal condition {rcond:.3e})")]
    Singular { rcond: f64 },
    /// G_D is still regular but its reciprocal condition fell below the caller's fraction of
    /// its value when the dependent DOFs were chosen: time to choose anew.
    #[error("reciprocal condition of G_D {now:.3e}, was {initial:.3e} when chosen")]
    IllConditioned { now: f64, initial: f64 },
}

/// The elimination S = [T] S_r for a fixed choice of dependent DOFs.
#[derive(Clone, Debug)]
pub struct Reduction {
    /// Global index of each reduced coordinate.
    pub independent: Vec<usize>,
    pub dependent: Vec<usize>,
    /// [T], n × n_r.
    pub t: DMatrix<f64>,
    /// d[T]/dt and d²[T]/dt²: a constraint that turns with the links makes [T] move.
    pub t_dot: DMatrix<f64>,
    pub t_ddot: DMatrix<f64>,
    /// The pivot ratio of G_D when this choice was made; later ratios are judged against it.
    pub initial_ratio: f64,
    g: DMatrix<f64>,
    g1: DMatrix<f64>,
    g2: DMatrix<f64>,
    work: Work,
}

/// Preallocated storage of [`Reduction::update_checked`], so that a step allocates nothing.
#[derive(Clone, Debug)]
struct Work {
    lu: crate::integrators::lu::Lu,
    gd: DMatrix<f64>,
    col: DVector<f64>,
    x: DMatrix<f64>,
    xd: DMatrix<f64>,
}

impl Work {
    fn new(m: usize, r: usize) -> Work {
        Work {
            lu: crate::integrators::lu::Lu::new(m),
            gd: DMatrix::zeros(m, m),
            col: DVector::zeros(m),
            x: DMatrix::zeros(m, r),
            xd: DMatrix::zeros(m, r),
        }
    }
}

/// When the ratio of the smallest to the largest pivot of G_D falls below this fraction of
/// its value when the dependent DOFs were chosen, they are chosen anew: it bounds the growth
/// of ‖G_D⁻¹ G_I‖ over that of the best choice to about 1/fraction.
pub const REPIVOT_RATIO: f64 = 0.1;

impl Reduction {
    /// Chooses dependent DOFs by complete pivoting on G at this configuration.
    pub fn new(c: &Constraints, n: usize, states: &[LinkState]) -> Result<Reduction, ReductionError> {
        let m = c.len();
        let mut g = DMatrix::zeros(m, n);
        c.matrix(n, states, &mut g);
        // Complete pivoting: the largest remaining entry picks row and column.
        let mut work = g.clone();
        let mut dependent = Vec::with_capacity(m);
        let mut rows_left: Vec<usize> = (0..m).collect();
        let scale = work.amax().max(f64::MIN_POSITIVE);
        for _ in 0..m {
            let mut best = (0.0, 0, 0);
            for &r in &rows_left {
                for col in 0..n {
                    if dependent.contains(&col) {
                        continue;
                    }
                    let v = work[(r, col)].abs();
                    if v > best.0 {
                        best = (v, r, col);
                    }
                }
            }
            if best.0 <= 1e-12 * scale {
                return Err(ReductionError::Dependent);
            }
            let (_, pr, pc) = best;
            rows_left.retain(|&r| r != pr);
            for &r in &rows_left {
                let f = work[(r, pc)] / work[(pr, pc)];
                if f != 0.0 {
                    for col in 0..n {
                        work[(r, col)] -= f * work[(pr, col)];
                    }
                }
            }
            dependent.push(pc);
        }
        let independent: Vec<usize> = (0..n).filter(|i| !dependent.contains(i)).collect();
        let mut red = Reduction {
            t: DMatrix::zeros(n, independent.len()),
            t_dot: DMatrix::zeros(n, independent.len()),
            t_ddot: DMatrix::zeros(n, independent.len()),
            initial_ratio: 1.0,
            g1: DMatrix::zeros(m, n),
            g2: DMatrix::zeros(m, n),
            work: Work::new(m, n - m),
            g,
            independent,
            dependent,
        };
        red.initial_ratio = 0.0;
        red.update_checked(c, states, 0.0)?;
        Ok(red)
    }

    /// Recomputes [T] at this configuration; [`ReductionError::IllConditioned`] when the
    /// reciprocal condition of G_D has fallen below `ratio` times its value when the choice
    /// was made (the caller then chooses anew), [`ReductionError::Singular`] when G_D is
    /// singular.
    pub fn update_checked(&mut self, c: &Constraints, states: &[LinkState], ratio: f64) -> Result<(), ReductionError> {
        c.rates(states, &mut self.g, &mut self.g1, &mut self.g2);
        let Reduction {
            dependent: dep,
            independent: ind,
            g,
            g1,
            g2,
            work: w,
            ..
        } = self;
        for (k, &d) in dep.iter().enumerate() {
            w.gd.set_column(k, &g.column(d));
        }
        w.lu.factor(&w.gd).map_err(|_| ReductionError::Singular { rcond: 0.0 })?;
        // The reciprocal condition number of G_D, judged against its value when chosen.
        let now = w.lu.rcond();
        if self.initial_ratio == 0.0 {
            if now.is_nan() || now <= 1e-12 {
                return Err(ReductionError::Singular { rcond: now });
            }
            self.initial_ratio = now;
        } else if now.is_nan() || now <= ratio * self.initial_ratio {
            return Err(ReductionError::IllConditioned {
                now,
                initial: self.initial_ratio,
            });
        }
        // G_D X = G_I and its time derivatives: X' = G_D⁻¹(Ġ_I − Ġ_D X),
        // X'' = G_D⁻¹(G̈_I − G̈_D X − 2 Ġ_D X'), column by column in place.
        let Work { lu, col, x, xd, .. } = w;
        // Σ_d G[r, dep[d]] · Y[d, k]
        let dmul = |g: &DMatrix<f64>, y: &DMatrix<f64>, r: usize, k: usize| -> f64 { dep.iter().enumerate().map(|(d, &c)| g[(r, c)] * y[(d, k)]).sum() };
        for (k, &i) in ind.iter().enumerate() {
            col.iter_mut().enumerate().for_each(|(r, v)| *v = g[(r, i)]);
            lu.solve_in_place(col);
            x.set_column(k, col);
        }
        for (k, &i) in ind.iter().enumerate() {
            for r in 0..col.len() {
                col[r] = g1[(r, i)] - dmul(g1, x, r, k);
            }
            lu.solve_in_place(col);
            xd.set_column(k, col);
        }
        self.t.fill(0.0);
        self.t_dot.fill(0.0);
        self.t_ddot.fill(0.0);
        for (k, &i) in ind.iter().enumerate() {
            self.t[(i, k)] = 1.0;
            for r in 0..col.len() {
                col[r] = g2[(r, i)] - dmul(g2, x, r, k) - 2.0 * dmul(g1, xd, r, k);
            }
            lu.solve_in_place(col);
            for (r, &d) in dep.iter().enumerate() {
                self.t[(d, k)] = -x[(r, k)];
                self.t_dot[(d, k)] = -xd[(r, k)];
                self.t_ddot[(d, k)] = -col[r];
            }
        }
        Ok(())
    }

    /// Reduced coordinates of a full vector (its independent entries).
    pub fn restrict(&self, full: &DVector<f64>) -> DVector<f64> {
        DVector::from_iterator(self.independent.len(), self.independent.iter().map(|&i| full[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Drive;
    use crate::scene::Scene;
    use crate::simulate::System;

    fn condensed_flexible_crank() -> System {
        let text = include_str!("../scenes/hossne-fourbar-flexible-crank.toml").replace("axial = \"flexible\"", "axial = \"rigid\"");
        System::new(&Scene::parse(&text, "test").unwrap()).unwrap()
    }

    /// [T] spans the null space of G, and Ṫ, T̈ are its time derivatives: checked against
    /// central differences of [T] with h = 1e-6 s. Measured: the differences fall as h²
    /// (truncation, 3e-3 → 3e-5 → 3e-7 for h = 1e-4 → 1e-6 at t = 1 ms), reaching about 2e-8
    /// of the largest entry for both rates at h = 1e-6, where round-off of the second
    /// difference (ε/h² · |T| ≈ 2e-4 absolute) is still below it; tolerance 1e-6 relative.
    #[test]
    fn the_elimination_and_its_rates_are_consistent() {
        let sys = condensed_flexible_crank();
        let model = &sys.model;
        let c = Constraints::new(model, true);
        assert_eq!(c.len(), 3, "one axial condition per element");
        let n = model.dofs;
        let states = |t: f64| model.mechanism.solve(sys.drive.crank(t)).unwrap();
        for t in [0.001, 0.013, 0.027, 0.05, 0.11] {
            let mut red = Reduction::new(&c, n, &states(t)).unwrap();
            let mut g = DMatrix::zeros(c.len(), n);
            let (mut g1, mut g2) = (g.clone(), g.clone());
            c.rates(&states(t), &mut g, &mut g1, &mut g2);
            assert!((&g * &red.t).amax() < 1e-14, "G T = 0");
            let (t_mat, t_dot, t_ddot) = (red.t.clone(), red.t_dot.clone(), red.t_ddot.clone());
            let h = 1e-6;
            red.update_checked(&c, &states(t + h), 0.0).unwrap();
            let tp = red.t.clone();
            red.update_checked(&c, &states(t - h), 0.0).unwrap();
            let tm = red.t.clone();
            let fd1 = (&tp - &tm) / (2.0 * h);
            let fd2 = (&tp - &t_mat * 2.0 + &tm) / (h * h);
            let scale1 = t_dot.amax().max(1.0);
            let scale2 = t_ddot.amax().max(1.0);
            assert!((&fd1 - &t_dot).amax() < 1e-6 * scale1, "Ṫ at t = {t}: {:e}", (&fd1 - &t_dot).amax());
            assert!((&fd2 - &t_ddot).amax() < 1e-6 * scale2, "T̈ at t = {t}: {:e}", (&fd2 - &t_ddot).amax());
        }
    }

    /// The errors are typed: a row given twice is dependent, and a configuration where the
    /// chosen G_D loses rank is singular.
    #[test]
    fn the_elimination_reports_why_it_fails() {
        let sys = condensed_flexible_crank();
        let model = &sys.model;
        let n = model.dofs;
        let c = Constraints::new(model, true);
        let states = |deg: f64| {
            model
                .mechanism
                .solve(crate::kinematics::CrankState {
                    angle: deg.to_radians(),
                    omega: 1.0,
                    alpha: 0.0,
                })
                .unwrap()
        };
        let twice = Constraints {
            rows: vec![c.rows[0].clone(), c.rows[0].clone()],
            joint_rows: Vec::new(),
        };
        assert_eq!(Reduction::new(&twice, n, &states(30.0)).unwrap_err(), ReductionError::Dependent);
        // A one-term row sin θ − sin θ₃₀ on the crank's first DOF: regular at 40°, exactly
        // zero (G_D singular) at 30°.
        let link = c.rows[0][0].link;
        let s30 = states(30.0)[link].angle.sin();
        let one = Constraints {
            rows: vec![vec![Term {
                dof: 0,
                link,
                a: -s30,
                b: 0.0,
                c: 1.0,
            }]],
            joint_rows: Vec::new(),
        };
        let mut red = Reduction::new(&one, n, &states(40.0)).unwrap();
        let err = red.update_checked(&one, &states(30.0), 0.0).unwrap_err();
        assert_eq!(err, ReductionError::Singular { rcond: 0.0 });
        assert!(red.update_checked(&one, &states(40.0), 0.0).is_ok(), "regular again away from it");
    }

    /// Through a whole revolution the crank axial condition U_A cos θ + V_A sin θ changes
    /// which DOF it can be solved for; the run chooses anew instead of dividing by a
    /// vanishing pivot, which the thesis' E.43 (q3 = −q4 tan θ₁) cannot.
    #[test]
    fn the_choice_of_independent_coordinates_follows_the_crank_round() {
        let mut sys = condensed_flexible_crank();
        let n = crate::integrators::Dynamics::dofs(&sys);
        let mut st = crate::integrators::State::new(0.0, nalgebra::DVector::zeros(n), nalgebra::DVector::zeros(n));
        let period = std::f64::consts::TAU / sys.drive.speed();
        let mut ls = crate::integrators::LinearSystem::zeros(n);
        for i in 0..720 {
            let t = period * i as f64 / 720.0;
            sys.prepare_step(t, &mut st).unwrap();
            crate::integrators::Dynamics::evaluate(&mut sys, t + period / 720.0, &mut ls).unwrap();
        }
        assert!(sys.repivots >= 2, "{} new choices in a revolution", sys.repivots);
    }
}

//! Stage 3 — the equations of motion, by Lagrange's equations applied symbolically to the
//! kinetic and potential energy of the element (thesis Ch. VI–VII).
//!
//! The element frame turns with the rigid link (angle θ); node 1 moves with velocity
//! (ẋ₁, ẏ₁) resolved in that frame (6.8–6.9). A point at x moves with (6.10)
//!
//! ```text
//! v = ( ẋ₁ + u̇ − θ̇ w ,  ẏ₁ + θ̇ (x + u) + ẇ )
//! ```
//!
//! so T = ½ m ∫₀ᴸ |v|² dx (6.12, rotary inertia neglected), V = ½ EA ∫ u'² + ½ EI ∫ w''²
//! (6.14) − m ∫ g·R dx (gravity; 6.15 is its part independent of the deformation). With
//! s the nodal coordinates, `d/dt ∂T/∂ṡ − ∂T/∂s + ∂V/∂s = 0` is linear in s, ṡ, s̈ and is
//! split by coefficient into
//!
//! ```text
//! M_D s̈ + gyroscopic ṡ + K_D s = Q + Q_gravity
//! ```
//!
//! Nothing here is written from the thesis' closed forms; the tests compare the result
//! with them.

use crate::matrix::Matrix;
use crate::poly::{Poly, Var};
use crate::shape::{dx, ShapeFunctions};

/// The derived equations of motion in the element frame.
#[derive(Clone, Debug)]
pub struct EquationsOfMotion {
    /// Coefficient of s̈.
    pub mass: Matrix,
    /// Coefficient of ṡ.
    pub gyroscopic: Matrix,
    /// Coefficient of s (elastic, centrifugal θ̇² and tangential θ̈ parts).
    pub dynamic_stiffness: Matrix,
    /// Right-hand side from the rigid-body motion, in ẋ₁, ẏ₁ and their rates ẍ₁ = d(ẋ₁)/dt.
    pub load: Matrix,
    /// The gravity load on the elastic coordinates, in gX, gY and c, s.
    pub gravity_load: Matrix,
    /// The kinetic energy T, for reference.
    pub kinetic_energy: Poly,
    /// The potential energy V, for reference.
    pub potential_energy: Poly,
}

/// How each variable changes in time; `None` for constants (L, m, EA, EI, x, gravity).
pub fn rate(v: Var) -> Option<Poly> {
    match v {
        Var::Q(i) => Some(Poly::var(Var::QDot(i))),
        Var::QDot(i) => Some(Poly::var(Var::QDDot(i))),
        Var::ThetaDot => Some(Poly::var(Var::ThetaDDot)),
        Var::ThetaDDot => Some(Poly::var(Var::ThetaDDDot)),
        Var::X1Dot => Some(Poly::var(Var::X1DDot)),
        Var::Y1Dot => Some(Poly::var(Var::Y1DDot)),
        Var::C => Some(Poly::var(Var::S).mul(&Poly::var(Var::ThetaDot)).neg()),
        Var::S => Some(Poly::var(Var::C).mul(&Poly::var(Var::ThetaDot))),
        Var::X1 | Var::Y1 => None,                             // they enter V only, which is never differentiated in time
        Var::QDDot(_) | Var::ThetaDDDot => Some(Poly::zero()), // never needed; see the linearity check
        _ => None,
    }
}

fn combine(shape: &[Poly], coord: fn(u16) -> Var) -> Poly {
    shape
        .iter()
        .enumerate()
        .fold(Poly::zero(), |acc, (i, n)| acc.add(&n.mul(&Poly::var(coord(i as u16)))))
}

/// Derives the equations of motion; fails if the result is not linear in the coordinates
/// (which would mean the energy was formed wrongly).
pub fn equations_of_motion(sf: &ShapeFunctions) -> Result<EquationsOfMotion, String> {
    let n = sf.n_u.len();
    let v = |var| Poly::var(var);
    let (u, w) = (combine(&sf.n_u, Var::Q), combine(&sf.n_w, Var::Q));
    let (u_dot, w_dot) = (combine(&sf.n_u, Var::QDot), combine(&sf.n_w, Var::QDot));
    let x = v(Var::X);
    let theta_dot = v(Var::ThetaDot);
    let vx = v(Var::X1Dot).add(&u_dot).sub(&theta_dot.mul(&w));
    let vy = v(Var::Y1Dot).add(&theta_dot.mul(&x.add(&u))).add(&w_dot);
    let half = Poly::constant(crate::poly::rat(1, 2));
    let integrate = |p: &Poly| p.integrate(Var::X, Var::L);
    let kinetic = integrate(&vx.mul(&vx).add(&vy.mul(&vy))).mul(&v(Var::M)).mul(&half);

    let u_x = combine(&dx(&sf.n_u, 1), Var::Q);
    let w_xx = combine(&dx(&sf.n_w, 2), Var::Q);
    let elastic = integrate(&u_x.mul(&u_x))
        .mul(&v(Var::EA))
        .add(&integrate(&w_xx.mul(&w_xx)).mul(&v(Var::EI)))
        .mul(&half);
    // Global position R = (X₁, Y₁) + rot(θ)·(x + u, w); V_g = −m ∫ g·R dx.
    let (c, s) = (v(Var::C), v(Var::S));
    let xu = x.add(&u);
    let rx = v(Var::X1).add(&c.mul(&xu)).sub(&s.mul(&w));
    let ry = v(Var::Y1).add(&s.mul(&xu)).add(&c.mul(&w));
    let g_dot_r = v(Var::GravityX).mul(&rx).add(&v(Var::GravityY).mul(&ry));
    let gravity = integrate(&g_dot_r).mul(&v(Var::M)).neg();
    let potential = elastic.add(&gravity);

    let mut mass = Matrix::zeros(n, n);
    let mut gyroscopic = Matrix::zeros(n, n);
    let mut dynamic_stiffness = Matrix::zeros(n, n);
    let mut load = vec![Poly::zero(); n];
    let mut gravity_load = vec![Poly::zero(); n];
    for i in 0..n {
        let i16 = i as u16;
        let momentum = kinetic.diff(Var::QDot(i16));
        let residual = momentum.time_derivative(rate).sub(&kinetic.diff(Var::Q(i16))).add(&potential.diff(Var::Q(i16)));
        if residual.contains(Var::ThetaDDDot) {
            return Err(format!("equation {} contains the third derivative of theta", i + 1));
        }
        for (m, coef) in residual.terms() {
            let states: Vec<_> = m.factors().iter().filter(|(var, _)| var.is_state()).collect();
            let term = Poly::term(coef.clone(), m.clone());
            match states.as_slice() {
                [] if m.exponent(Var::GravityX) != 0 || m.exponent(Var::GravityY) != 0 => gravity_load[i].add_assign(&term.neg()),
                [] => load[i].add_assign(&term.neg()),
                [(var, 1)] => {
                    let rest = term.coeff(*var, 1);
                    let (target, j) = match *var {
                        Var::QDDot(j) => (&mut mass, j),
                        Var::QDot(j) => (&mut gyroscopic, j),
                        Var::Q(j) => (&mut dynamic_stiffness, j),
                        _ => unreachable!(),
                    };
                    let mut entry = target.get(i, j as usize).clone();
                    entry.add_assign(&rest);
                    target.set(i, j as usize, entry);
                }
                _ => return Err(format!("equation {} is not linear in the coordinates: term {term}", i + 1)),
            }
        }
    }
    Ok(EquationsOfMotion {
        mass,
        gyroscopic,
        dynamic_stiffness,
        load: Matrix::column(load),
        gravity_load: Matrix::column(gravity_load),
        kinetic_energy: kinetic,
        potential_energy: potential,
    })
}

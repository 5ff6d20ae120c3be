//! Stage 3b — the next-order strain terms that the linear theory drops (issue 16).
//!
//! With the axial strain of moderate rotations, ε = u′ + ½ w′², the strain energy of the
//! element is
//!
//! ```text
//! V = ½ EA ∫ ε² dx + ½ EI ∫ w″² dx = V₂ + V₃ + V₄,
//! V₃ = ½ EA ∫ u′ w′² dx      (cubic in the DOFs),
//! V₄ = ⅛ EA ∫ w′⁴ dx         (quartic),
//! ```
//!
//! V₂ the linear theory's ½ sᵀ\[K]s. The internal force ∂(V₃ + V₄)/∂s splits into three
//! effects, each with its exact Jacobian (the tangent stiffness):
//!
//! - **axial force** (the w-DOF rows of ∂V₃/∂s): EA ∫ u′ w′ N_w′ᵀ dx, the geometric
//!   stiffness of the element's own elastic axial force N = EA u′ acting on the slope; its
//!   w–w tangent is \[K_G] (the linear theory's geometric stiffness) at P(x) = EA u′(x), checked;
//! - **foreshortening** (the u-DOF rows of ∂V₃/∂s): ½ EA ∫ w′² N_u′ᵀ dx, the pull that bending
//!   puts on the chord (a bent link is shorter between its ends);
//! - **quartic** (∂V₄/∂s): ½ EA ∫ w′³ N_w′ᵀ dx, the stiffening of large slopes.
//!
//! The sum of the three forces is ∂(V₃ + V₄)/∂s and the sum of their tangents its Hessian,
//! symmetric; [`nonlinear_strain`] checks them exactly.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::Zero;

use crate::matrix::Matrix;
use crate::poly::{rat, Monomial, Poly, Var};
use crate::shape::{dx, ElementSpec, Field, ShapeFunctions};

/// The derived nonlinear strain terms of one element, in the element frame, polynomials in
/// L, EA and the element DOFs q₁…q_n.
#[derive(Clone, Debug)]
pub struct NonlinearStrain {
    /// V₃ = ½ EA ∫ u′ w′² dx.
    pub cubic_energy: Poly,
    /// V₄ = ⅛ EA ∫ w′⁴ dx.
    pub quartic_energy: Poly,
    /// Internal force of the elastic axial force on the slope (w rows of ∂V₃/∂s).
    pub axial_force: Matrix,
    /// Internal force of the foreshortening on the chord (u rows of ∂V₃/∂s).
    pub foreshortening: Matrix,
    /// Internal force of the quartic term, ∂V₄/∂s.
    pub quartic: Matrix,
    /// ∂(axial_force)/∂s.
    pub axial_force_tangent: Matrix,
    /// ∂(foreshortening)/∂s.
    pub foreshortening_tangent: Matrix,
    /// ∂(quartic)/∂s.
    pub quartic_tangent: Matrix,
}

#[cfg(test)]
fn combine(v: &[Poly]) -> Poly {
    v.iter()
        .enumerate()
        .fold(Poly::zero(), |acc, (i, p)| acc.add(&p.mul(&Poly::var(Var::Q(i as u16)))))
}

#[cfg(test)]
fn integral(p: &Poly) -> Poly {
    p.integrate(Var::X, Var::L)
}

fn jacobian(f: &Matrix) -> Matrix {
    let n = f.rows();
    Matrix::from_fn(n, n, |i, j| f.get(i, 0).diff(Var::Q(j as u16)))
}

/// A shape-function derivative in ξ = x/L: N′(x) = L^scale · Σ_p coeffs[p] ξ^p. Every
/// derivative of the family is homogeneous in (x, L), so this is exact, and products of
/// them integrate as ∫₀ᴸ Π N′ dx = L^(1 + Σ scale) ∫₀¹ Π (Σ c ξ^p) dξ with pure rationals.
struct Scaled {
    scale: i32,
    coeffs: Vec<BigRational>,
}

fn scaled(p: &Poly) -> Result<Option<Scaled>, String> {
    let mut scale = None;
    let mut coeffs: Vec<BigRational> = Vec::new();
    for (m, c) in p.terms() {
        let (e_x, e_l) = (m.exponent(Var::X), m.exponent(Var::L));
        if m.factors().len() > usize::from(e_x != 0) + usize::from(e_l != 0) || e_x < 0 {
            return Err(format!("shape-function derivative {p} is not a polynomial in x and L alone"));
        }
        if *scale.get_or_insert(e_x + e_l) != e_x + e_l {
            return Err(format!("shape-function derivative {p} is not homogeneous in x and L"));
        }
        let k = e_x as usize;
        if coeffs.len() <= k {
            coeffs.resize(k + 1, BigRational::zero());
        }
        coeffs[k] += c;
    }
    Ok(scale.map(|scale| Scaled { scale, coeffs }))
}

fn product(a: &[BigRational], b: &[BigRational]) -> Vec<BigRational> {
    let mut out = vec![BigRational::zero(); a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// ∫₀¹ (Σ a_p ξ^p)(Σ b_q ξ^q) dξ = Σ a_p b_q / (p + q + 1).
fn integral_of_product(a: &[BigRational], b: &[BigRational]) -> BigRational {
    let mut sum = BigRational::zero();
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            sum += x * y / BigInt::from(i + j + 1);
        }
    }
    sum
}

/// c · EA · L^l · Π q_i.
fn term(c: BigRational, l: i32, qs: &[usize]) -> Poly {
    let m = qs.iter().fold(Monomial::var(Var::EA, 1).mul(&Monomial::var(Var::L, l)), |m, &i| {
        m.mul(&Monomial::var(Var::Q(i as u16), 1))
    });
    Poly::term(c, m)
}

/// The number of distinct orderings of a sorted index tuple: k! / Π (multiplicity!).
fn orderings(sorted: &[usize]) -> BigRational {
    let fact = |n: usize| (1..=n).product::<usize>();
    let mut denom = 1;
    let mut run = 1;
    for w in sorted.windows(2) {
        if w[0] == w[1] {
            run += 1;
        } else {
            denom *= fact(run);
            run = 1;
        }
    }
    denom *= fact(run);
    BigRational::new(BigInt::from(fact(sorted.len())), BigInt::from(denom))
}

/// Derives the terms and checks them: Euler's theorem for the homogeneous energies
/// (q·∂V₃/∂q = 3V₃, q·∂V₄/∂q = 4V₄), the Hessian's symmetry, and (for u′ of degree ≤ 2 in
/// x, axial continuity ≤ 1) the axial-force tangent against `geometric` with P(x) = EA u′(x).
/// The energies are assembled from the exact integrals of products of shape-function
/// derivatives, one per distinct index tuple (a multiple-integral form of ½EA∫u′w′² and
/// ⅛EA∫w′⁴ that stays fast for high orders); a unit test compares them with the energy
/// integrated from ε = u′ + ½w′² directly.
pub fn nonlinear_strain(spec: &ElementSpec, sf: &ShapeFunctions, geometric: &Matrix) -> Result<NonlinearStrain, String> {
    let n = sf.n_u.len();
    let dofs = spec.dof_list();
    let is_u = |i: usize| dofs[i].field == Field::U;
    let slope: Vec<(usize, Scaled)> = dx(&sf.n_w, 1)
        .iter()
        .enumerate()
        .filter_map(|(i, p)| scaled(p).transpose().map(|s| s.map(|s| (i, s))))
        .collect::<Result<_, _>>()?;
    let strain: Vec<(usize, Scaled)> = dx(&sf.n_u, 1)
        .iter()
        .enumerate()
        .filter_map(|(i, p)| scaled(p).transpose().map(|s| s.map(|s| (i, s))))
        .collect::<Result<_, _>>()?;
    // Products of two slopes, i ≤ j, shared by both energies.
    let mut pairs = Vec::new();
    for (a, (i, si)) in slope.iter().enumerate() {
        for (j, sj) in &slope[a..] {
            pairs.push(((*i, *j), si.scale + sj.scale, product(&si.coeffs, &sj.coeffs)));
        }
    }
    let mut cubic_energy = Poly::zero();
    for (a, sa) in &strain {
        for &((i, j), scale, ref p) in &pairs {
            let c = integral_of_product(&sa.coeffs, p) * orderings(&[i, j]) * rat(1, 2);
            cubic_energy.add_assign(&term(c, 1 + sa.scale + scale, &[*a, i, j]));
        }
    }
    let mut quartic_energy = Poly::zero();
    for (x, &((i, j), s1, ref p1)) in pairs.iter().enumerate() {
        for &((k, l), s2, ref p2) in &pairs[x..] {
            // Each sorted quadruple i ≤ j ≤ k ≤ l once: the pair (i, j) then (k, l) with j ≤ k.
            if j > k {
                continue;
            }
            let c = integral_of_product(p1, p2) * orderings(&[i, j, k, l]) * rat(1, 8);
            quartic_energy.add_assign(&term(c, 1 + s1 + s2, &[i, j, k, l]));
        }
    }
    let grad = |v: &Poly| Matrix::column((0..n).map(|i| v.diff(Var::Q(i as u16))).collect());
    let cubic_force = grad(&cubic_energy);
    let axial_force = Matrix::column((0..n).map(|i| if is_u(i) { Poly::zero() } else { cubic_force.get(i, 0).clone() }).collect());
    let foreshortening = Matrix::column((0..n).map(|i| if is_u(i) { cubic_force.get(i, 0).clone() } else { Poly::zero() }).collect());
    let quartic = grad(&quartic_energy);
    let euler = |f: &Matrix| (0..n).fold(Poly::zero(), |acc, i| acc.add(&f.get(i, 0).mul(&Poly::var(Var::Q(i as u16)))));
    if euler(&cubic_force) != cubic_energy.scale(&rat(3, 1)) || euler(&quartic) != quartic_energy.scale(&rat(4, 1)) {
        return Err("the nonlinear strain energies are not homogeneous of degree 3 and 4 in the DOFs".into());
    }
    let axial_force_tangent = jacobian(&axial_force);
    let foreshortening_tangent = jacobian(&foreshortening);
    let quartic_tangent = jacobian(&quartic);
    let hessian = axial_force_tangent.add(&foreshortening_tangent).add(&quartic_tangent);
    if !hessian.is_symmetric() {
        return Err("the tangent of the nonlinear strain terms is not symmetric".into());
    }
    if !quartic_tangent.is_symmetric() {
        return Err("the quartic tangent is not symmetric".into());
    }
    // The w–w block of the axial-force tangent is the geometric stiffness of P = EA u′.
    let u_x = dx(&sf.n_u, 1)
        .iter()
        .enumerate()
        .fold(Poly::zero(), |acc, (i, p)| acc.add(&p.mul(&Poly::var(Var::Q(i as u16)))));
    let p = u_x.mul(&Poly::var(Var::EA));
    let degree = p.terms().map(|(m, _)| m.exponent(Var::X)).max().unwrap_or(0);
    if degree <= 2 {
        let mut k_g = geometric.clone();
        for (j, var) in [Var::P0, Var::P1, Var::P2].into_iter().enumerate() {
            let cj = p.coeff(Var::X, j as i32);
            k_g = k_g.map(|e| e.substitute(var, &cj).expect("P appears to non-negative powers"));
        }
        for i in (0..n).filter(|&i| !is_u(i)) {
            for j in (0..n).filter(|&j| !is_u(j)) {
                if axial_force_tangent.get(i, j) != k_g.get(i, j) {
                    return Err(format!("the axial-force tangent ({}, {}) differs from K_G of P = EA u'", i + 1, j + 1));
                }
            }
        }
    }
    Ok(NonlinearStrain {
        cubic_energy,
        quartic_energy,
        axial_force,
        foreshortening,
        quartic,
        axial_force_tangent,
        foreshortening_tangent,
        quartic_tangent,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::derive;

    /// The energy V₃ + V₄ of a cubic element equals ½ EA ∫ (u′ + ½w′²)² − ½ EA ∫ u′², formed
    /// here from ε itself rather than from the split.
    #[test]
    fn energy_is_the_strain_energy_of_the_moderate_rotation_strain() {
        for spec in [ElementSpec::CUBIC, ElementSpec::QUINTIC, ElementSpec::new(2, 1).unwrap()] {
            let e = derive(spec).unwrap();
            let (u_x, w_x) = (combine(&dx(&e.shape.n_u, 1)), combine(&dx(&e.shape.n_w, 1)));
            let strain = u_x.add(&w_x.mul(&w_x).scale(&rat(1, 2)));
            let full = integral(&strain.mul(&strain))
                .sub(&integral(&u_x.mul(&u_x)))
                .mul(&Poly::var(Var::EA))
                .scale(&rat(1, 2));
            let nl = &e.nonlinear;
            assert_eq!(nl.cubic_energy.add(&nl.quartic_energy), full, "{}", spec.name());
        }
    }

    /// Uniform curvature κ: w = κx²/2 is exact in the cubic element (w(L) = κL²/2,
    /// w′(L) = κL), and V₄ = ⅛ EA ∫ (κx)⁴ dx = EA κ⁴ L⁵ / 40, exactly.
    #[test]
    fn quartic_energy_of_uniform_curvature_is_the_closed_form() {
        let e = derive(ElementSpec::CUBIC).unwrap();
        let kappa = Poly::var(Var::P0); // a free symbol standing for κ
        let l = Poly::var(Var::L);
        let mut v = e.nonlinear.quartic_energy.clone();
        for (i, d) in e.dofs.iter().enumerate() {
            let value = match (d.field, d.node, d.derivative) {
                (Field::W, 1, 0) => kappa.mul(&l.pow(2)).scale(&rat(1, 2)),
                (Field::W, 1, 1) => kappa.mul(&l),
                _ => Poly::zero(),
            };
            v = v.substitute(Var::Q(i as u16), &value).unwrap();
        }
        let expected = Poly::term(
            rat(1, 40),
            Monomial::var(Var::EA, 1).mul(&Monomial::var(Var::P0, 4)).mul(&Monomial::var(Var::L, 5)),
        );
        assert_eq!(v, expected);
    }
}

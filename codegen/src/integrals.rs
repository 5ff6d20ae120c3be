//! Stage 2 — the energy integrals of the thesis (App. B, eqs B.1–B.7; App. D), exactly over
//! 0 ≤ x ≤ L. Mass per unit length `m` is not inside these: it multiplies them later.

use crate::matrix::Matrix;
use crate::poly::{Poly, Var};
use crate::shape::{dx, ShapeFunctions};

/// The integrals with the thesis' names; vectors are columns.
#[derive(Clone, Debug)]
pub struct Integrals {
    /// (E) = ∫ N_uᵀ dx (B.1).
    pub e: Matrix,
    /// \[B] = ∫ N_uᵀ N_u dx (B.2).
    pub b: Matrix,
    /// \[A] = ∫ N_uᵀ N_w dx (B.3).
    pub a: Matrix,
    /// (G) = ∫ N_wᵀ dx (B.4).
    pub g: Matrix,
    /// \[M] = ∫ N_wᵀ N_w dx (B.5).
    pub m: Matrix,
    /// (N) = ∫ x N_uᵀ dx (B.6).
    pub n: Matrix,
    /// (L) = ∫ x N_wᵀ dx (B.7).
    pub l: Matrix,
    /// \[K₁] = EA ∫ N_u'ᵀ N_u' dx, the axial part of \[K].
    pub k_axial: Matrix,
    /// \[K₂] = EI ∫ N_w''ᵀ N_w'' dx, the bending part of \[K].
    pub k_bending: Matrix,
    /// \[K] = \[K₁] + \[K₂] (D.28), from V₁ = ½ EA ∫ u'² + ½ EI ∫ w''² (6.14).
    pub k: Matrix,
    /// \[K_Gj] = ∫ xʲ N_w'ᵀ N_w' dx, j = 0, 1, 2: the geometric (axial-force) stiffness of an
    /// axial force P(x) = P₀ + P₁x + P₂x² is Σ Pⱼ \[K_Gj], from V_G = ½ ∫ P w'² dx. Not in the
    /// thesis, whose linear theory drops the product of the axial force and the slope.
    pub k_geometric: [Matrix; 3],
    /// The coefficients D_j of (w'')² = Σ D_j x^j in the nodal coordinates q_i (D.9–D.22).
    pub curvature_squared: Vec<Poly>,
}

fn integral(p: &Poly) -> Poly {
    p.integrate(Var::X, Var::L)
}

fn vector_integral(v: &[Poly], weight: &Poly) -> Matrix {
    Matrix::column(v.iter().map(|p| integral(&p.mul(weight))).collect())
}

fn outer_integral(a: &[Poly], b: &[Poly]) -> Matrix {
    Matrix::from_fn(a.len(), b.len(), |i, j| integral(&a[i].mul(&b[j])))
}

pub fn integrals(sf: &ShapeFunctions) -> Integrals {
    let (nu, nw) = (&sf.n_u, &sf.n_w);
    let one = Poly::one();
    let x = Poly::var(Var::X);
    let k_axial = outer_integral(&dx(nu, 1), &dx(nu, 1)).scale(&Poly::var(Var::EA));
    let nw2 = dx(nw, 2);
    let k_bending = outer_integral(&nw2, &nw2).scale(&Poly::var(Var::EI));
    let nw1 = dx(nw, 1);
    let k_geometric = [0, 1, 2].map(|j| {
        let weight = x.pow(j);
        Matrix::from_fn(nw.len(), nw.len(), |a, b| integral(&nw1[a].mul(&nw1[b]).mul(&weight)))
    });
    let curvature: Poly = nw2
        .iter()
        .enumerate()
        .fold(Poly::zero(), |acc, (i, p)| acc.add(&p.mul(&Poly::var(Var::Q(i as u16)))));
    let curvature_sq = curvature.mul(&curvature);
    let degree = curvature_sq.terms().map(|(m, _)| m.exponent(Var::X)).max().unwrap_or(0);
    Integrals {
        e: vector_integral(nu, &one),
        b: outer_integral(nu, nu),
        a: outer_integral(nu, nw),
        g: vector_integral(nw, &one),
        m: outer_integral(nw, nw),
        n: vector_integral(nu, &x),
        l: vector_integral(nw, &x),
        k: k_axial.add(&k_bending),
        k_axial,
        k_bending,
        k_geometric,
        curvature_squared: (0..=degree).map(|j| curvature_sq.coeff(Var::X, j)).collect(),
    }
}

//! The baseline a user would write without ked's kernels: nalgebra, the shape functions
//! evaluated numerically at Gauss–Legendre points, the local blocks assembled by rank-one
//! updates, and [T] X [T]ᵀ by matrix products.
//!
//! Used by the `kernels` bench (what is timed) and by `tests/kernels.rs` (which checks that
//! it computes the same blocks as the generated kernels, so that the comparison is honest).
//!
//! Only the shape functions' coefficients come from ked-codegen, once, at setup: every
//! Hermite shape function is φ_i(x) = L^{d_i} ψ_i(x/L) with d_i the derivative order of
//! its DOF and ψ_i a polynomial with rational coefficients, so ψ_i (and ψ_i', ψ_i'') are
//! stored as f64 coefficient lists and evaluated by Horner's rule on every call.
//! Per call, with ∫ over [0, L] by quadrature exact for the integrands' degree:
//!
//! ```text
//! M_D = m ∫ (N_uᵀN_u + N_wᵀN_w)             A_D = m ∫ (N_uᵀN_w − N_wᵀN_u)
//! gyroscopic = −2 θ̇ A_D                     K = EA ∫ N_u'ᵀN_u' + EI ∫ N_w''ᵀN_w''
//! K_D = K − θ̇² M_D − θ̈ A_D                  Q = −m ∫ (N_uᵀ (a_x1 − θ̇² x) + N_wᵀ (a_y1 + θ̈ x))
//! ```
//!
//! with a_x1 = ẍ₁ − θ̇ ẏ₁ and a_y1 = ÿ₁ + θ̇ ẋ₁ the acceleration of node 1 in the element
//! frame (the rates ẍ₁, ÿ₁ being those of the `load` kernels).

use ked_codegen::shape::Field;
use ked_codegen::Element;
use nalgebra::{SMatrix, SVector};

/// The inputs of the global blocks `mass_global`, `gyroscopic_global`,
/// `dynamic_stiffness_global` and `load_global`.
#[derive(Clone, Copy, Debug)]
pub struct Inputs {
    pub l: f64,
    pub m: f64,
    pub ea: f64,
    pub ei: f64,
    pub thetadot: f64,
    pub thetaddot: f64,
    pub x1dot: f64,
    pub y1dot: f64,
    pub x1ddot: f64,
    pub y1ddot: f64,
    pub c: f64,
    pub s: f64,
}

/// The four global blocks.
#[derive(Clone, Debug)]
#[allow(dead_code)] // The bench only black-boxes them; tests/kernels.rs reads them.
pub struct GlobalBlocks<const N: usize> {
    pub mass: SMatrix<f64, N, N>,
    pub gyroscopic: SMatrix<f64, N, N>,
    pub dynamic_stiffness: SMatrix<f64, N, N>,
    pub load: SVector<f64, N>,
}

/// One DOF's shape function in the natural coordinate ξ = x/L.
struct ShapeFn {
    axial: bool,
    /// d_i: φ_i(x) = L^{d_i} ψ_i(x/L).
    derivative: i32,
    /// ψ_i, ascending powers of ξ.
    psi: Vec<f64>,
    /// ψ_i' for an axial DOF (strain u'), ψ_i'' for a transverse one (curvature w'').
    strain: Vec<f64>,
}

/// Everything fixed at setup: shape-function coefficients, Gauss points and where [T]
/// puts c and s.
pub struct Baseline<const N: usize> {
    shape: Vec<ShapeFn>,
    /// Gauss–Legendre points and weights on [0, 1].
    points: Vec<(f64, f64)>,
    /// (u, w) DOF indices of each node.
    rotated: [(usize, usize); 2],
}

fn derivative(c: &[f64]) -> Vec<f64> {
    c.iter().enumerate().skip(1).map(|(p, a)| p as f64 * a).collect()
}

fn horner(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &a| acc * x + a)
}

/// Gauss–Legendre rule with `n` points on [0, 1] (exact to degree 2n − 1), by Newton's
/// method on the Legendre polynomial.
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut t = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 0.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, t);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * t * p1 - (k - 1) as f64 * p0) / k as f64;
                    (p0, p1) = (p1, p2);
                }
                dp = n as f64 * (t * p1 - p0) / (t * t - 1.0);
                let step = p1 / dp;
                t -= step;
                if step.abs() < 1e-16 {
                    break;
                }
            }
            let w = 2.0 / ((1.0 - t * t) * dp * dp);
            ((1.0 - t) / 2.0, w / 2.0)
        })
        .collect()
}

impl<const N: usize> Baseline<N> {
    /// Reads ψ_i off the exact shape functions at L = 1, in f64.
    pub fn new(element: &Element) -> Self {
        assert_eq!(element.dofs.len(), N, "baseline size");
        let shape = element
            .dofs
            .iter()
            .enumerate()
            .map(|(i, dof)| {
                let axial = dof.field == Field::U;
                let phi = if axial { &element.shape.n_u[i] } else { &element.shape.n_w[i] };
                let degree = phi.terms().map(|(m, _)| m.exponent(ked_codegen::poly::Var::X)).max().unwrap_or(0);
                let psi: Vec<f64> = (0..=degree).map(|p| phi.coeff(ked_codegen::poly::Var::X, p).eval(|_| 1.0)).collect();
                let d1 = derivative(&psi);
                let strain = if axial { d1 } else { derivative(&d1) };
                ShapeFn {
                    axial,
                    derivative: dof.derivative as i32,
                    psi,
                    strain,
                }
            })
            .collect();
        let k = element.spec.continuity.max(element.spec.axial_continuity) as usize;
        // The highest integrand degree is that of N_wᵀN_w: 2(2k + 1).
        let points = gauss_legendre(2 * k + 2);
        let find = |node: u8, field: Field| {
            element
                .dofs
                .iter()
                .position(|d| d.node == node && d.field == field && d.derivative == 0)
                .unwrap()
        };
        let rotated = [(find(0, Field::U), find(0, Field::W)), (find(1, Field::U), find(1, Field::W))];
        Baseline { shape, points, rotated }
    }

    /// The global blocks, computed as described in the module docs.
    pub fn global_blocks(&self, p: &Inputs) -> GlobalBlocks<N> {
        let (l, td, tdd) = (p.l, p.thetadot, p.thetaddot);
        let mut mass = SMatrix::<f64, N, N>::zeros();
        let mut a = SMatrix::<f64, N, N>::zeros();
        let mut k = SMatrix::<f64, N, N>::zeros();
        let mut q = SVector::<f64, N>::zeros();
        let ax1 = p.x1ddot - td * p.y1dot;
        let ay1 = p.y1ddot + td * p.x1dot;
        let inv_l = 1.0 / l;
        for &(xi, w) in &self.points {
            let (x, wx) = (xi * l, w * l);
            let mut nu = SVector::<f64, N>::zeros();
            let mut nw = SVector::<f64, N>::zeros();
            let mut du = SVector::<f64, N>::zeros();
            let mut ddw = SVector::<f64, N>::zeros();
            for (i, f) in self.shape.iter().enumerate() {
                let scale = l.powi(f.derivative);
                let value = scale * horner(&f.psi, xi);
                if f.axial {
                    nu[i] = value;
                    du[i] = scale * inv_l * horner(&f.strain, xi);
                } else {
                    nw[i] = value;
                    ddw[i] = scale * inv_l * inv_l * horner(&f.strain, xi);
                }
            }
            mass.ger(wx, &nu, &nu, 1.0);
            mass.ger(wx, &nw, &nw, 1.0);
            a.ger(wx, &nu, &nw, 1.0);
            k.ger(wx * p.ea, &du, &du, 1.0);
            k.ger(wx * p.ei, &ddw, &ddw, 1.0);
            q.axpy(-wx * (ax1 - td * td * x), &nu, 1.0);
            q.axpy(-wx * (ay1 + tdd * x), &nw, 1.0);
        }
        mass *= p.m;
        let a_d = (a - a.transpose()) * p.m;
        let gyroscopic = a_d * (-2.0 * td);
        let dynamic_stiffness = k - mass * (td * td) - a_d * tdd;
        q *= p.m;

        let mut t = SMatrix::<f64, N, N>::identity();
        for &(iu, iw) in &self.rotated {
            t[(iu, iu)] = p.c;
            t[(iu, iw)] = -p.s;
            t[(iw, iu)] = p.s;
            t[(iw, iw)] = p.c;
        }
        let tt = t.transpose();
        GlobalBlocks {
            mass: t * mass * tt,
            gyroscopic: t * gyroscopic * tt,
            dynamic_stiffness: t * dynamic_stiffness * tt,
            load: t * q,
        }
    }
}

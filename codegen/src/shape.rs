//! Stage 1 — shape functions: the nodal conditions \[C] of an element spec, their exact
//! inverse, and the interpolation of `u` and `w` (thesis Ch. V and App. C, generalised).

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::Zero;

use crate::matrix::{invert_rational, scaled_matrix, Matrix};
use crate::poly::{Monomial, Poly, Var};

/// An element of the Hermite family: transverse `w` of degree 2k+1 carrying
/// `w, w', …, w^(k)` at each node, axial `u` of degree 2k_a+1 carrying `u, …, u^(k_a)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ElementSpec {
    /// Transverse Hermite continuity k ≥ 1 (1 cubic, 2 the thesis' quintic, 3 septic, …).
    pub continuity: u32,
    /// Axial continuity k_a ≥ 0 (0: linear `u`, as the thesis).
    pub axial_continuity: u32,
}

/// The largest continuity the generator accepts: beyond it the exact integrals grow past
/// what anybody embeds, and the emitted kernels past what a compiler handles comfortably.
pub const MAX_CONTINUITY: u32 = 8;

impl ElementSpec {
    pub const CUBIC: ElementSpec = ElementSpec {
        continuity: 1,
        axial_continuity: 0,
    };
    pub const QUINTIC: ElementSpec = ElementSpec {
        continuity: 2,
        axial_continuity: 0,
    };
    pub const SEPTIC: ElementSpec = ElementSpec {
        continuity: 3,
        axial_continuity: 0,
    };

    pub fn new(continuity: u32, axial_continuity: u32) -> Result<Self, String> {
        if !(1..=MAX_CONTINUITY).contains(&continuity) {
            return Err(format!("transverse continuity must be 1..={MAX_CONTINUITY}, got {continuity}"));
        }
        if axial_continuity > MAX_CONTINUITY {
            return Err(format!("axial continuity must be 0..={MAX_CONTINUITY}, got {axial_continuity}"));
        }
        Ok(ElementSpec { continuity, axial_continuity })
    }

    /// By name: `cubic`, `quintic`, `septic` (linear axial).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "cubic" => Some(Self::CUBIC),
            "quintic" => Some(Self::QUINTIC),
            "septic" => Some(Self::SEPTIC),
            _ => None,
        }
    }

    /// A short name, also the kernel module name: `cubic`, `quintic`, `septic` for linear
    /// axial interpolation and k ≤ 3, otherwise `hermite_k4` or `hermite_k2_a1`.
    pub fn name(&self) -> String {
        match (self.continuity, self.axial_continuity) {
            (1, 0) => "cubic".into(),
            (2, 0) => "quintic".into(),
            (3, 0) => "septic".into(),
            (k, 0) => format!("hermite_k{k}"),
            (k, a) => format!("hermite_k{k}_a{a}"),
        }
    }

    pub fn dofs_per_node(&self) -> usize {
        (self.axial_continuity + 1 + self.continuity + 1) as usize
    }

    pub fn dofs(&self) -> usize {
        2 * self.dofs_per_node()
    }

    /// The element DOFs in order: per node `u, u', …, w, w', …`.
    pub fn dof_list(&self) -> Vec<Dof> {
        let mut out = Vec::with_capacity(self.dofs());
        for node in 0..2 {
            for d in 0..=self.axial_continuity {
                out.push(Dof {
                    node,
                    field: Field::U,
                    derivative: d,
                });
            }
            for d in 0..=self.continuity {
                out.push(Dof {
                    node,
                    field: Field::W,
                    derivative: d,
                });
            }
        }
        out
    }

    /// The polynomial coefficients in the thesis' order (eq 5.3): the low-degree half
    /// `B_0…B_ka, A_0…A_k`, then the high-degree half.
    pub fn coefficient_slots(&self) -> Vec<(Field, u32)> {
        let (a, k) = (self.axial_continuity, self.continuity);
        let mut out = Vec::with_capacity(self.dofs());
        out.extend((0..=a).map(|p| (Field::U, p)));
        out.extend((0..=k).map(|p| (Field::W, p)));
        out.extend((a + 1..=2 * a + 1).map(|p| (Field::U, p)));
        out.extend((k + 1..=2 * k + 1).map(|p| (Field::W, p)));
        out
    }
}

/// Which displacement a DOF or coefficient belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Field {
    /// Axial displacement u.
    U,
    /// Transverse displacement w.
    W,
}

/// One nodal degree of freedom: `d^derivative field / dx^derivative` at node 0 (x = 0) or 1 (x = L).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Dof {
    pub node: u8,
    pub field: Field,
    pub derivative: u32,
}

impl Dof {
    /// E.g. `u(0)`, `w''(L)`.
    pub fn label(&self) -> String {
        let f = match self.field {
            Field::U => "u",
            Field::W => "w",
        };
        let primes = match self.derivative {
            0..=3 => "'".repeat(self.derivative as usize),
            d => format!("^({d})"),
        };
        format!("{f}{primes}({})", if self.node == 0 { "0" } else { "L" })
    }
}

/// The result of stage 1.
#[derive(Clone, Debug)]
pub struct ShapeFunctions {
    /// \[C]: nodal values of the coefficient basis, (s) = \[C](A) (eq 5.16).
    pub c: Matrix,
    /// \[C]⁻¹ (eq 5.23).
    pub c_inv: Matrix,
    /// u(x) = N_u(x)·s, one entry per DOF (zero at transverse DOFs).
    pub n_u: Vec<Poly>,
    /// w(x) = N_w(x)·s, one entry per DOF (zero at axial DOFs).
    pub n_w: Vec<Poly>,
}

fn falling_factorial(p: u32, j: u32) -> BigInt {
    (p - j + 1..=p).map(BigInt::from).product()
}

/// Builds \[C] from the nodal conditions and inverts it exactly.
///
/// Every condition is homogeneous in L: the entry for DOF `d^j/dx^j` and coefficient
/// `x^p` is `C₁·L^(p−j)` with `C₁` a pure rational (its value at L = 1). Hence
/// \[C] = diag(L^−j)·\[C₁]·diag(L^p) and \[C]⁻¹ = diag(L^−p)·\[C₁]⁻¹·diag(L^j): the inverse is
/// exact rational Gauss–Jordan on \[C₁], and the product \[C]\[C]⁻¹ = I is checked exactly.
pub fn shape_functions(spec: &ElementSpec) -> Result<ShapeFunctions, String> {
    let dofs = spec.dof_list();
    let slots = spec.coefficient_slots();
    let c1: Vec<Vec<BigRational>> = dofs
        .iter()
        .map(|dof| {
            slots
                .iter()
                .map(|&(field, p)| {
                    let j = dof.derivative;
                    let value = if field != dof.field || p < j || (dof.node == 0 && p != j) {
                        BigInt::zero()
                    } else {
                        falling_factorial(p, j)
                    };
                    BigRational::from_integer(value)
                })
                .collect()
        })
        .collect();
    let c1_inv = invert_rational(&c1).ok_or_else(|| format!("nodal conditions of {} are singular", spec.name()))?;
    let row_j: Vec<Monomial> = dofs.iter().map(|d| Monomial::var(Var::L, -(d.derivative as i32))).collect();
    let col_p: Vec<Monomial> = slots.iter().map(|&(_, p)| Monomial::var(Var::L, p as i32)).collect();
    let inv = |ms: &[Monomial]| ms.iter().map(Monomial::inverse).collect::<Vec<_>>();
    let c = scaled_matrix(&c1, &row_j, &col_p);
    let c_inv = scaled_matrix(&c1_inv, &inv(&col_p), &inv(&row_j));
    if c.mul(&c_inv) != Matrix::identity(dofs.len()) {
        return Err(format!("[C][C]^-1 is not the identity for {}", spec.name()));
    }
    let basis = |want: Field| {
        Matrix::row(
            slots
                .iter()
                .map(|&(field, p)| if field == want { Poly::var_pow(Var::X, p as i32) } else { Poly::zero() })
                .collect(),
        )
    };
    let n_u = basis(Field::U).mul(&c_inv).entries().to_vec();
    let n_w = basis(Field::W).mul(&c_inv).entries().to_vec();
    Ok(ShapeFunctions { c, c_inv, n_u, n_w })
}

impl ShapeFunctions {
    /// The shape function of each DOF in its own field (the thesis' φ_i, eqs 6.17–6.28).
    pub fn per_dof(&self, spec: &ElementSpec) -> Vec<Poly> {
        spec.dof_list()
            .iter()
            .enumerate()
            .map(|(i, d)| match d.field {
                Field::U => self.n_u[i].clone(),
                Field::W => self.n_w[i].clone(),
            })
            .collect()
    }
}

/// `d^n/dx^n` of every entry.
pub fn dx(v: &[Poly], n: u32) -> Vec<Poly> {
    v.iter().map(|p| (0..n).fold(p.clone(), |acc, _| acc.diff(Var::X))).collect()
}

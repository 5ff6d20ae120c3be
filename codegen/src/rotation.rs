//! Stage 4 — rotation to global axes (thesis App. E): \[T] turns (u, w) at each node by θ,
//! (S_global) = \[T](s), so a block X becomes \[T]\[X]\[T]ᵀ and a load (Q) becomes \[T](Q).
//!
//! \[T] depends on time through θ; the terms in Ṫ and T̈ that a time-varying \[T] adds to the
//! global equations are not part of this stage (the thesis drops them too).

use crate::matrix::Matrix;
use crate::poly::{Poly, Var};
use crate::shape::{ElementSpec, Field};

/// \[T] for an element spec, in the symbols c = cos θ and s = sin θ.
pub fn rotation(spec: &ElementSpec) -> Matrix {
    let dofs = spec.dof_list();
    let mut t = Matrix::identity(dofs.len());
    for node in 0..2u8 {
        let find = |field| dofs.iter().position(|d| d.node == node && d.field == field && d.derivative == 0).unwrap();
        let (iu, iw) = (find(Field::U), find(Field::W));
        let (c, s) = (Poly::var(Var::C), Poly::var(Var::S));
        t.set(iu, iu, c.clone());
        t.set(iu, iw, s.neg());
        t.set(iw, iu, s);
        t.set(iw, iw, c);
    }
    t
}

/// \[T]\[X]\[T]ᵀ.
pub fn to_global(t: &Matrix, x: &Matrix) -> Matrix {
    t.mul(x).mul(&t.transpose())
}

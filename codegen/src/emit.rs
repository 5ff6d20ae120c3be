//! Stage 7 — emission: each derived block becomes one straight-line Rust function.
//!
//! A block is a matrix (or vector) of exact polynomials. Its function computes each
//! distinct entry once (entries equal up to sign share one value), never computes a zero,
//! and evaluates every monomial at most once: powers of a parameter and products of
//! parameters are hoisted into `let` bindings that later ones build on. Constants are the
//! correctly rounded f64 of the exact rationals. Nothing loops and nothing allocates.

use std::collections::BTreeMap;
use std::fmt::Write;

use num_rational::BigRational;
use num_traits::{One, Signed};
use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};

use crate::element::Element;
use crate::matrix::Matrix;
use crate::poly::{rational_to_f64, Monomial, Poly, Var};
use crate::shape::dx;

/// The command that regenerates the checked-in kernels; named in every generated item.
pub const REGENERATE: &str = "cargo run --bin ked -- generate";

/// One emitted function.
pub struct Block {
    /// Function name, e.g. `mass_global`.
    pub name: String,
    /// The key of the exact object in `ked derive` output.
    pub object: &'static str,
    /// One line on what it is.
    pub title: &'static str,
    /// Parameters, in signature order.
    pub params: Vec<Var>,
    /// Whether the block is rotated to global axes.
    pub global: bool,
    pub value: Matrix,
}

const FRAME: [Var; 2] = [Var::C, Var::S];

/// A block's name, object, doc line, parameters, local value and global value.
type BlockRow = (&'static str, &'static str, &'static str, Vec<Var>, Matrix, Matrix);

/// The blocks of an element, local then global, each with its fixed signature.
pub fn blocks(e: &Element) -> Vec<Block> {
    use Var::*;
    let local: Vec<BlockRow> = vec![
        ("mass", "M_D", "Mass matrix M_D, the coefficient of s''", vec![L, M], e.eom.mass.clone(), e.global.mass.clone()),
        (
            "gyroscopic",
            "gyroscopic",
            "Gyroscopic (Coriolis) matrix, the coefficient of s' (= -2 thetadot A_D)",
            vec![L, M, ThetaDot],
            e.eom.gyroscopic.clone(),
            e.global.gyroscopic.clone(),
        ),
        ("stiffness", "K", "Elastic stiffness K (axial EA and bending EI)", vec![L, EA, EI], e.integrals.k.clone(), e.global.stiffness.clone()),
        ("centrifugal", "centrifugal", "Centrifugal stiffness, the coefficient of thetadot^2 in K_D", vec![L, M], e.centrifugal.clone(), e.global.centrifugal.clone()),
        ("tangential", "tangential", "Tangential stiffness, the coefficient of thetaddot in K_D", vec![L, M], e.tangential.clone(), e.global.tangential.clone()),
        (
            "geometric_stiffness",
            "K_G",
            "Geometric (axial-force) stiffness for the axial force P(x) = p0 + p1 x + p2 x^2 along the element (tension positive, x from node 1): p0 K_G0 + p1 K_G1 + p2 K_G2, K_Gj = int x^j N_w'^T N_w' dx",
            vec![L, P0, P1, P2],
            e.geometric.clone(),
            e.global.geometric.clone(),
        ),
        (
            "dynamic_stiffness",
            "K_D",
            "Dynamic stiffness K_D = K + thetadot^2 centrifugal + thetaddot tangential, the coefficient of s",
            vec![L, M, EA, EI, ThetaDot, ThetaDDot],
            e.eom.dynamic_stiffness.clone(),
            e.global.dynamic_stiffness.clone(),
        ),
        (
            "load",
            "Q",
            "Rigid-body inertia load Q, in the node-1 velocity (x1dot, y1dot) in the element frame and its rates x1ddot = d(x1dot)/dt, y1ddot = d(y1dot)/dt",
            vec![L, M, ThetaDot, ThetaDDot, X1Dot, Y1Dot, X1DDot, Y1DDot],
            e.eom.load.clone(),
            e.global.load.clone(),
        ),
        (
            "load_accel",
            "Q_accel",
            "Rigid-body inertia load Q, in the node-1 acceleration (ax1, ay1) resolved in the element frame",
            vec![L, M, ThetaDot, ThetaDDot, Ax1, Ay1],
            e.load_accel.clone(),
            e.global.load_accel.clone(),
        ),
    ];
    let mut out = Vec::new();
    for (name, object, title, params, local_value, _) in &local {
        out.push(Block {
            name: name.to_string(),
            object,
            title,
            params: params.clone(),
            global: false,
            value: local_value.clone(),
        });
    }
    out.push(Block {
        name: "gravity_load".into(),
        object: "Q_gravity",
        title: "Gravity load on the elastic coordinates, for the global gravity vector (gx, gy)",
        params: vec![L, M, GravityX, GravityY, C, S],
        global: false,
        value: e.eom.gravity_load.clone(),
    });
    // The terms a time-varying [T] adds to the global equations (the thesis drops them).
    out.push(Block {
        name: "frame_damping_global".into(),
        object: "frame_damping_T",
        title: "Frame-rate damping 2 [T] M_D [T']^T, the coefficient of S' that the rotation rate adds in global axes",
        params: vec![L, M, ThetaDot, C, S],
        global: true,
        value: e.global.frame_damping.clone(),
    });
    out.push(Block {
        name: "frame_stiffness_global".into(),
        object: "frame_stiffness_T",
        title: "Frame-rate stiffness [T] M_D [T'']^T + [T] gyroscopic [T']^T, the coefficient of S that the rotation adds in global axes",
        params: vec![L, M, ThetaDot, ThetaDDot, C, S],
        global: true,
        value: e.global.frame_stiffness.clone(),
    });
    // Interpolation, for strains and deformed shapes at any station 0 <= x <= L.
    let shape = |name: &str, object: &'static str, title: &'static str, v: Vec<Poly>| Block {
        name: name.to_string(),
        object,
        title,
        params: vec![L, X],
        global: false,
        value: Matrix::column(v),
    };
    let (nu, nw) = (&e.shape.n_u, &e.shape.n_w);
    out.push(shape("shape_u", "N_u", "Axial interpolation N_u(x), u(x) = N_u(x) s", nu.clone()));
    out.push(shape("shape_u_x", "N_u_x", "Axial strain interpolation N_u'(x), u'(x) = N_u'(x) s", dx(nu, 1)));
    out.push(shape("shape_w", "N_w", "Transverse interpolation N_w(x), w(x) = N_w(x) s", nw.clone()));
    out.push(shape("shape_w_x", "N_w_x", "Slope interpolation N_w'(x), w'(x) = N_w'(x) s", dx(nw, 1)));
    out.push(shape(
        "shape_w_xx",
        "N_w_xx",
        "Curvature interpolation N_w''(x), w''(x) = N_w''(x) s",
        dx(nw, 2),
    ));
    let global_object = |o: &str| -> &'static str {
        match o {
            "M_D" => "M_T",
            "gyroscopic" => "gyroscopic_T",
            "K" => "stiffness_T",
            "centrifugal" => "centrifugal_T",
            "tangential" => "tangential_T",
            "K_G" => "K_G_T",
            "K_D" => "K_T",
            "Q" => "Q_T",
            "Q_accel" => "Q_accel_T",
            _ => unreachable!(),
        }
    };
    for (name, object, title, params, _, global_value) in local {
        let mut params = params;
        params.extend(FRAME);
        out.push(Block {
            name: format!("{name}_global"),
            object: global_object(object),
            title,
            params,
            global: true,
            value: global_value,
        });
    }
    out.push(Block {
        name: "gravity_load_global".into(),
        object: "Q_gravity_T",
        title: "Gravity load on the elastic coordinates, for the global gravity vector (gx, gy)",
        params: vec![L, M, GravityX, GravityY, C, S],
        global: true,
        value: e.global.gravity_load.clone(),
    });
    out
}

/// The Rust name of a parameter.
pub fn param_ident(v: Var) -> &'static str {
    match v {
        Var::L => "l",
        Var::M => "m",
        Var::EA => "ea",
        Var::EI => "ei",
        Var::ThetaDot => "thetadot",
        Var::ThetaDDot => "thetaddot",
        Var::X1Dot => "x1dot",
        Var::Y1Dot => "y1dot",
        Var::X1DDot => "x1ddot",
        Var::Y1DDot => "y1ddot",
        Var::Ax1 => "ax1",
        Var::Ay1 => "ay1",
        Var::GravityX => "gx",
        Var::GravityY => "gy",
        Var::C => "c",
        Var::S => "s",
        Var::X => "x",
        Var::P0 => "p0",
        Var::P1 => "p1",
        Var::P2 => "p2",
        other => panic!("{} is not a kernel parameter", other.name()),
    }
}

/// The name `ked kernel --set` uses for a parameter (the symbol names of `ked derive`).
pub fn param_key(v: Var) -> String {
    v.name()
}

/// What an emitted function costs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCount {
    pub nonzeros: usize,
    pub distinct: usize,
    pub multiplications: usize,
    pub additions: usize,
    pub divisions: usize,
}

impl OpCount {
    pub fn flops(&self) -> usize {
        self.multiplications + self.additions + self.divisions
    }
}

/// Builds straight-line code for one block: hoisted `let`s, then the entries.
struct Body {
    lets: Vec<TokenStream>,
    powers: BTreeMap<(Var, i32), Ident>,
    monomials: BTreeMap<Monomial, Ident>,
    ops: OpCount,
}

fn lit(c: &BigRational) -> Literal {
    Literal::f64_unsuffixed(rational_to_f64(c))
}

impl Body {
    fn new() -> Self {
        Body {
            lets: Vec::new(),
            powers: BTreeMap::new(),
            monomials: BTreeMap::new(),
            ops: OpCount::default(),
        }
    }

    fn fresh(&self, base: String) -> Ident {
        Ident::new(&base, Span::call_site())
    }

    /// `v^e` as an identifier, built by repeated multiplication from `v` or `1/v`.
    fn power(&mut self, v: Var, e: i32) -> TokenStream {
        let p = format_ident!("{}", param_ident(v));
        if e == 1 {
            return quote!(#p);
        }
        if let Some(id) = self.powers.get(&(v, e)) {
            return quote!(#id);
        }
        let name = if e > 0 {
            format!("{}{}", param_ident(v), e)
        } else if e == -1 {
            format!("inv_{}", param_ident(v))
        } else {
            format!("inv_{}{}", param_ident(v), -e)
        };
        let id = self.fresh(name);
        let expr = if e == -1 {
            self.ops.divisions += 1;
            quote!(1.0 / #p)
        } else {
            let step = if e > 0 { 1 } else { -1 };
            let prev = self.power(v, e - step);
            let unit = self.power(v, step);
            self.ops.multiplications += 1;
            quote!(#prev * #unit)
        };
        self.lets.push(quote!(let #id = #expr;));
        self.powers.insert((v, e), id.clone());
        quote!(#id)
    }

    /// A monomial as an expression, hoisting every proper prefix product it is built from.
    fn monomial(&mut self, m: &Monomial) -> Option<TokenStream> {
        let f = m.factors();
        match f.len() {
            0 => None,
            1 => Some(self.power(f[0].0, f[0].1)),
            n => {
                if let Some(id) = self.monomials.get(m) {
                    return Some(quote!(#id));
                }
                let mut prefix = Monomial::one();
                for &(v, e) in &f[..n - 1] {
                    prefix = prefix.mul(&Monomial::var(v, e));
                }
                let head = self.monomial(&prefix).unwrap();
                let (v, e) = f[n - 1];
                let tail = self.power(v, e);
                let id = self.fresh(format!("t{}", self.monomials.len()));
                self.ops.multiplications += 1;
                self.lets.push(quote!(let #id = #head * #tail;));
                self.monomials.insert(m.clone(), id.clone());
                Some(quote!(#id))
            }
        }
    }

    /// `c·m`, with `c = ±1` folded; the sign of `c` is left to the caller.
    fn scaled(&mut self, c: &BigRational, m: &Monomial) -> TokenStream {
        let c = c.abs();
        match (self.monomial(m), c.is_one()) {
            (None, _) => {
                let l = lit(&c);
                quote!(#l)
            }
            (Some(mt), true) => mt,
            (Some(mt), false) => {
                self.ops.multiplications += 1;
                let l = lit(&c);
                quote!(#l * #mt)
            }
        }
    }

    /// A polynomial whose leading coefficient is positive: the common monomial factor
    /// times the sum of the rest.
    fn value(&mut self, p: &Poly) -> TokenStream {
        let terms: Vec<(&Monomial, &BigRational)> = p.terms().collect();
        if terms.len() == 1 {
            return self.scaled(terms[0].1, terms[0].0);
        }
        let mut common = Monomial::one();
        for &(v, _) in terms[0].0.factors() {
            let e_min = terms.iter().map(|(m, _)| m.exponent(v)).min().unwrap();
            let e_max = terms.iter().map(|(m, _)| m.exponent(v)).max().unwrap();
            // Factor v out only when every term has it with the same sign of exponent.
            let e = if e_min > 0 {
                e_min
            } else if e_max < 0 {
                e_max
            } else {
                0
            };
            common = common.mul(&Monomial::var(v, e));
        }
        let inv = common.inverse();
        let mut sum = TokenStream::new();
        for (k, (m, c)) in terms.iter().enumerate() {
            let t = self.scaled(c, &m.mul(&inv));
            let neg = c.is_negative();
            sum = match (k, neg) {
                (0, false) => t,
                (0, true) => quote!(-#t),
                (_, false) => quote!(#sum + #t),
                (_, true) => quote!(#sum - #t),
            };
        }
        self.ops.additions += terms.len() - 1;
        match self.monomial(&common) {
            None => sum,
            Some(g) => {
                self.ops.multiplications += 1;
                quote!(#g * (#sum))
            }
        }
    }
}

/// The value of every nonzero entry of several matrices, sharing every hoisted power,
/// monomial and value between them: the `let`s, and per matrix and entry `Some(±value)`.
#[allow(clippy::type_complexity)]
fn entry_values(mats: &[&Matrix]) -> (Vec<TokenStream>, Vec<Vec<Vec<Option<TokenStream>>>>, OpCount) {
    let mut body = Body::new();
    // Distinct entries up to sign, in row-major order of first appearance.
    let mut distinct: Vec<Poly> = Vec::new();
    let mut uses: Vec<usize> = Vec::new();
    let mut places: Vec<(usize, usize, usize, usize, bool)> = Vec::new();
    for (o, m) in mats.iter().enumerate() {
        for i in 0..m.rows() {
            for j in 0..m.cols() {
                let p = m.get(i, j);
                if p.is_zero() {
                    continue;
                }
                let neg = p.terms().next().unwrap().1.is_negative();
                let key = if neg { p.neg() } else { p.clone() };
                let k = match distinct.iter().position(|d| *d == key) {
                    Some(k) => k,
                    None => {
                        distinct.push(key);
                        uses.push(0);
                        distinct.len() - 1
                    }
                };
                uses[k] += 1;
                places.push((o, i, j, k, neg));
            }
        }
    }
    let mut values: Vec<TokenStream> = Vec::new();
    for (k, d) in distinct.iter().enumerate() {
        let v = body.value(d);
        if uses[k] > 1 {
            let id = format_ident!("v{}", k);
            body.lets.push(quote!(let #id = #v;));
            values.push(quote!(#id));
        } else {
            values.push(v);
        }
    }
    let mut entries: Vec<Vec<Vec<Option<TokenStream>>>> = mats.iter().map(|m| vec![vec![None; m.cols()]; m.rows()]).collect();
    for &(o, i, j, k, neg) in &places {
        let v = &values[k];
        entries[o][i][j] = Some(if neg { quote!(-#v) } else { quote!(#v) });
    }
    let ops = OpCount {
        nonzeros: places.len(),
        distinct: distinct.len(),
        ..body.ops
    };
    (body.lets, entries, ops)
}

/// `out[i] = v;` or `out[i][j] = v;` for one entry.
fn assign(m: &Matrix, out: &Ident, i: usize, j: usize, v: TokenStream) -> TokenStream {
    let (li, lj) = (Literal::usize_unsuffixed(i), Literal::usize_unsuffixed(j));
    if m.is_vector() {
        quote!(#out[#li] = #v;)
    } else {
        quote!(#out[#li][#lj] = #v;)
    }
}

/// Straight-line code for several outputs at once, sharing every hoisted power, monomial
/// and value between them: the `let`s, then the assignments of each output.
fn straight_line(outputs: &[(&Matrix, &Ident)]) -> (Vec<TokenStream>, Vec<Vec<TokenStream>>, OpCount) {
    let mats: Vec<&Matrix> = outputs.iter().map(|(m, _)| *m).collect();
    let (lets, entries, ops) = entry_values(&mats);
    let assigns = outputs
        .iter()
        .zip(entries)
        .map(|((m, out), e)| {
            let mut a = Vec::new();
            for (i, row) in e.into_iter().enumerate() {
                for (j, v) in row.into_iter().enumerate() {
                    if let Some(v) = v {
                        a.push(assign(m, out, i, j, v));
                    }
                }
            }
            a
        })
        .collect();
    (lets, assigns, ops)
}

/// The function for one block, and what it costs.
pub fn block_fn(element: &Element, block: &Block) -> (TokenStream, OpCount) {
    let m = &block.value;
    let n = m.rows();
    for p in &block.value.entries().iter().flat_map(|p| p.vars()).collect::<Vec<_>>() {
        assert!(block.params.contains(p), "block {} uses {} outside its signature", block.name, p.name());
    }
    let out_id = format_ident!("out");
    let (lets, mut assigns, ops) = straight_line(&[(m, &out_id)]);
    let (lets, assigns) = (&lets, assigns.remove(0));
    let used: std::collections::BTreeSet<Var> = m.entries().iter().flat_map(|p| p.vars()).collect();
    let args = block.params.iter().map(|&v| {
        let name = if used.contains(&v) {
            param_ident(v).to_string()
        } else {
            format!("_{}", param_ident(v))
        };
        let id = format_ident!("{}", name);
        quote!(#id: f64)
    });
    let name = format_ident!("{}", block.name);
    let dim = Literal::usize_unsuffixed(n);
    let (ret, zero) = if m.is_vector() {
        (quote!([f64; #dim]), quote!([0.0; #dim]))
    } else {
        (quote!([[f64; #dim]; #dim]), quote!([[0.0; #dim]; #dim]))
    };
    let frame = if block.global {
        "global axes ([T] X [T]^T, [T] Q; c = cos theta, s = sin theta)"
    } else {
        "the element frame"
    };
    let mut doc = String::new();
    let _ = writeln!(doc, " {} of the `{}` element, in {}.", block.title, element.name(), frame);
    let _ = writeln!(doc);
    let _ = writeln!(
        doc,
        " Element: transverse continuity k = {}, axial continuity {}, {} DOFs ordered {}.",
        element.spec.continuity,
        element.spec.axial_continuity,
        n,
        element.dofs.iter().map(|d| d.label()).collect::<Vec<_>>().join(", ")
    );
    let checked_in = crate::generate::CHECKED_IN.contains(&element.spec);
    let (derive_args, origin) = if checked_in {
        (format!("--element {}", element.name()), format!("regenerate with `{REGENERATE}`"))
    } else {
        (
            format!("--continuity {} --axial-continuity {}", element.spec.continuity, element.spec.axial_continuity),
            format!(
                "generated at compile time by `ked_derive::element_kernels!(continuity = {}, axial_continuity = {})`",
                element.spec.continuity, element.spec.axial_continuity
            ),
        )
    };
    let _ = writeln!(doc, " Exact formula: object `{}` of `ked derive {derive_args}`; {origin}.", block.object);
    let _ = write!(
        doc,
        " Cost: {} nonzero entries ({} distinct up to sign), {} multiplications, {} additions, {} divisions.",
        ops.nonzeros, ops.distinct, ops.multiplications, ops.additions, ops.divisions
    );
    let doc_lines = doc.lines().map(|l| quote!(#[doc = #l]));
    let many = block.params.len() > 7;
    let allow = if many { quote!(#[allow(clippy::too_many_arguments)]) } else { quote!() };
    let out_decl = if assigns.is_empty() {
        quote!(let out = #zero;)
    } else {
        quote!(let mut out = #zero;)
    };
    let tokens = quote! {
        #(#doc_lines)*
        #[inline]
        #[must_use]
        #allow
        pub fn #name(#(#args),*) -> #ret {
            #(#lets)*
            #out_decl
            #(#assigns)*
            out
        }
    };
    (tokens, ops)
}

/// One function for every global block of a link that rotates, in one pass that shares
/// every subexpression, with each effect of the rotation switched by a const generic: a
/// scene's set of effects is one monomorphised instance in which the disabled terms are not
/// computed. Returns (mass, damping, stiffness, elastic, load) = (M_T, [gyroscopic_T] +
/// [frame damping], [T][K][T]ᵀ + [θ̇² centrifugal_T] + [θ̈ tangential_T] + [frame
/// stiffness], [T][K][T]ᵀ, [T] Q_accel); the elastic stiffness is there for
/// stiffness-proportional damping.
fn fused_global_fn(element: &Element) -> (TokenStream, OpCount) {
    let g = &element.global;
    let (w, a) = (Poly::var(Var::ThetaDot), Poly::var(Var::ThetaDDot));
    let centrifugal = g.centrifugal.scale(&w.mul(&w));
    let tangential = g.tangential.scale(&a);
    // Contributions in a fixed order; each is switched by the flag named beside it.
    let flags = ["", "GYROSCOPIC", "FRAME_RATE", "", "CENTRIFUGAL", "TANGENTIAL", "FRAME_RATE", ""];
    let mats = [
        &g.mass,
        &g.gyroscopic,
        &g.frame_damping,
        &g.stiffness,
        &centrifugal,
        &tangential,
        &g.frame_stiffness,
        &g.load_accel,
    ];
    // Which contributions make up each output.
    let outputs: [(&str, &[usize]); 5] = [
        ("mass", &[0]),
        ("damping", &[1, 2]),
        ("stiffness", &[3, 4, 5, 6]),
        ("elastic", &[3]),
        ("load", &[7]),
    ];
    let (lets, entries, ops) = entry_values(&mats);
    let n = element.dofs.len();
    let dim = Literal::usize_unsuffixed(n);
    let mut decls = Vec::new();
    let mut assigns = Vec::new();
    for (name, parts) in outputs {
        let out = format_ident!("{}", name);
        let shape = mats[parts[0]];
        let mut any = false;
        let (rows, cols) = (shape.rows(), shape.cols());
        for (i, j) in (0..rows).flat_map(|i| (0..cols).map(move |j| (i, j))) {
            let present: Vec<(usize, TokenStream)> = parts.iter().filter_map(|&p| Some((p, entries[p][i][j].clone()?))).collect();
            match present.as_slice() {
                [] => continue,
                // A lone switched term: assign it only when its flag is on.
                [(p, v)] if !flags[*p].is_empty() => {
                    let f = format_ident!("{}", flags[*p]);
                    let a = assign(shape, &out, i, j, v.clone());
                    assigns.push(quote!(if #f { #a }));
                }
                _ => {
                    let terms = present.iter().map(|(p, v)| {
                        if flags[*p].is_empty() {
                            v.clone()
                        } else {
                            let f = format_ident!("{}", flags[*p]);
                            quote!((if #f { #v } else { 0.0 }))
                        }
                    });
                    assigns.push(assign(shape, &out, i, j, quote!(#(#terms)+*)));
                }
            }
            any = true;
        }
        let zero = if shape.is_vector() {
            quote!([0.0; #dim])
        } else {
            quote!([[0.0; #dim]; #dim])
        };
        decls.push(if any { quote!(let mut #out = #zero;) } else { quote!(let #out = #zero;) });
    }
    let mut doc = String::new();
    let _ = writeln!(
        doc,
        " All global blocks of the `{}` element for a link that rotates, in one pass that shares every subexpression.",
        element.name()
    );
    let _ = writeln!(
        doc,
        " `(mass, damping, stiffness, elastic, load)` = (`mass_global`, [`gyroscopic_global`] + [`frame_damping_global`], `stiffness_global` + [θ̇² `centrifugal_global`] + [θ̈ `tangential_global`] + [`frame_stiffness_global`], `stiffness_global`, `load_accel_global`),"
    );
    let _ = writeln!(
        doc,
        " each bracketed term present when its const flag (`GYROSCOPIC`, `CENTRIFUGAL`, `TANGENTIAL`, `FRAME_RATE`) is true: an instance computes only its own terms."
    );
    let _ = writeln!(doc);
    let _ = write!(
        doc,
        " Cost with every flag on: {} nonzero entries ({} distinct up to sign), {} multiplications, {} additions (and one per summed term), {} divisions.",
        ops.nonzeros, ops.distinct, ops.multiplications, ops.additions, ops.divisions
    );
    let doc_lines = doc.lines().map(|l| quote!(#[doc = #l]));
    let tokens = quote! {
        #(#doc_lines)*
        #[inline]
        #[must_use]
        #[allow(clippy::too_many_arguments, clippy::type_complexity, non_snake_case)]
        pub fn global_blocks<const GYROSCOPIC: bool, const CENTRIFUGAL: bool, const TANGENTIAL: bool, const FRAME_RATE: bool>(
            l: f64, m: f64, ea: f64, ei: f64, thetadot: f64, thetaddot: f64, ax1: f64, ay1: f64, c: f64, s: f64,
        ) -> ([[f64; #dim]; #dim], [[f64; #dim]; #dim], [[f64; #dim]; #dim], [[f64; #dim]; #dim], [f64; #dim]) {
            #(#lets)*
            #(#decls)*
            #(#assigns)*
            (mass, damping, stiffness, elastic, load)
        }
    };
    (tokens, ops)
}

/// The items of one element's kernel module (what `generated/src/<name>.rs` holds and
/// what `ked_derive` expands to inside `pub mod <name> { … }`).
pub fn module_items(element: &Element) -> (TokenStream, Vec<(String, OpCount)>) {
    let n = Literal::usize_unsuffixed(element.dofs.len());
    let k = Literal::u32_unsuffixed(element.spec.continuity);
    let ka = Literal::u32_unsuffixed(element.spec.axial_continuity);
    let labels = element.dofs.iter().map(|d| d.label());
    let mut fns = Vec::new();
    let mut costs = Vec::new();
    let blocks = blocks(element);
    for b in &blocks {
        let (f, ops) = block_fn(element, b);
        fns.push(f);
        costs.push((b.name.clone(), ops));
    }
    let (fused, fused_ops) = fused_global_fn(element);
    fns.push(fused);
    costs.push(("global_blocks".to_string(), fused_ops));
    let dispatch = dispatch_fn(&blocks);
    let tokens = quote! {
        /// Number of degrees of freedom of the element.
        pub const DOFS: usize = #n;
        /// Transverse Hermite continuity k.
        pub const CONTINUITY: u32 = #k;
        /// Axial continuity (0: linear).
        pub const AXIAL_CONTINUITY: u32 = #ka;
        /// The DOFs in order.
        pub const DOF_LABELS: [&str; #n] = [#(#labels),*];
        #(#fns)*
        #dispatch
    };
    (tokens, costs)
}

/// `evaluate(block, value, out)`: any block by name, its inputs looked up by symbol name,
/// written row-major into `out`; returns (rows, cols), or `None` for an unknown block or
/// an `out` too small. For auditing tools such as `ked kernel`; solvers call the typed
/// functions directly.
fn dispatch_fn(blocks: &[Block]) -> TokenStream {
    let arms = blocks.iter().map(|b| {
        let name = &b.name;
        let f = format_ident!("{}", b.name);
        let args = b.params.iter().map(|&v| {
            let key = param_key(v);
            quote!(value(#key))
        });
        let rows = Literal::usize_unsuffixed(b.value.rows());
        let cols = Literal::usize_unsuffixed(b.value.cols());
        if b.value.is_vector() {
            quote!(#name => {
                let r = #f(#(#args),*);
                out.get_mut(..#rows)?.copy_from_slice(&r);
                Some((#rows, 1))
            })
        } else {
            quote!(#name => {
                let r = #f(#(#args),*);
                let out = out.get_mut(..#rows * #cols)?;
                for (row, dst) in r.iter().zip(out.chunks_exact_mut(#cols)) {
                    dst.copy_from_slice(row);
                }
                Some((#rows, #cols))
            })
        }
    });
    let names = blocks.iter().map(|b| &b.name);
    let count = Literal::usize_unsuffixed(blocks.len());
    quote! {
        /// The names of every block function of this module.
        pub const BLOCKS: [&str; #count] = [#(#names),*];

        /// Evaluates the block called `block`, looking up each input by its symbol name
        /// (`L`, `m`, `EA`, `EI`, `thetadot`, `thetaddot`, `x1dot`, `y1dot`, `x1ddot`,
        /// `y1ddot`, `ax1`, `ay1`, `gX`, `gY`, `P0`, `P1`, `P2`, `c`, `s`, `x`), and writes it row-major into `out`.
        /// Returns `(rows, cols)`, or `None` for an unknown block or a too small `out`.
        /// Meant for auditing tools; solvers call the typed functions directly.
        pub fn evaluate(block: &str, value: &dyn Fn(&str) -> f64, out: &mut [f64]) -> Option<(usize, usize)> {
            match block {
                #(#arms)*
                _ => None,
            }
        }
    }
}

/// Formats items as a file with a header naming the command that regenerates it.
pub fn format_file(header: &str, items: TokenStream) -> String {
    let file: syn::File = syn::parse2(items).expect("emitted tokens parse as a file");
    let mut out = String::new();
    for line in header.lines() {
        let _ = writeln!(out, "// {line}");
    }
    out.push('\n');
    out.push_str(&prettyplease::unparse(&file));
    out
}

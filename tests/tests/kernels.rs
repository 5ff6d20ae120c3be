//! The kernels: the checked-in `ked-kernels` and the `ked_derive::element_kernels!` macro.
//!
//! - freshness: the files in generated/ are exactly what the generator writes;
//! - the macro: its quintic is the checked-in quintic token for token and bit for bit, and
//!   it builds elements that are not checked in (k = 4, and a C¹ axial element);
//! - correctness: every block of every module agrees with the exact derivation, evaluated
//!   in f64 only at the end (`Poly::eval`), to 1e-13 of the block's largest entry, at
//!   random parameters over wide ranges; exact zeros are +0.0; the dispatcher rejects
//!   unknown blocks and short buffers;
//! - the bench baseline (nalgebra and Gauss quadrature) computes the same blocks as the
//!   kernels, so that `cargo bench -p ked-tests --bench kernels` compares like with like.

use std::path::Path;
use std::sync::OnceLock;

use ked_codegen::emit::{blocks, Block};
use ked_codegen::poly::{rational_to_f64, Poly, Var};
use ked_codegen::{derive, Element, ElementSpec};
use num_rational::BigRational;
use num_traits::Zero;
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use quote::ToTokens;

#[path = "../benches/baseline/mod.rs"]
mod baseline;

// The macro, for an element that is not checked in (12 DOFs), a C¹ axial one, and the
// quintic under another name. `macro_quintic` is expanded again as text below, with the
// same arguments.
ked_derive::element_kernels!(continuity = 4);
ked_derive::element_kernels!(continuity = 2, axial_continuity = 1);
ked_derive::element_kernels!(continuity = 2, axial_continuity = 0, module = macro_quintic);

// ---------------------------------------------------------------------------------------
// Freshness.

#[test]
fn generated_kernels_are_fresh() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../generated"));
    let stale = ked_codegen::generate::stale_files(dir).expect("the generator runs");
    let report: String = stale.iter().map(|(path, diff)| format!("stale: {}\n{diff}\n", path.display())).collect();
    assert!(stale.is_empty(), "{report}run `{}` to regenerate", ked_codegen::emit::REGENERATE);
}

// ---------------------------------------------------------------------------------------
// The modules under test and their exact derivations.

type Evaluate = fn(&str, &dyn Fn(&str) -> f64, &mut [f64]) -> Option<(usize, usize)>;

/// One kernel module, seen through its dispatcher.
struct Kernels {
    module: &'static str,
    spec: ElementSpec,
    evaluate: Evaluate,
    blocks: &'static [&'static str],
    dof_labels: &'static [&'static str],
    dofs: usize,
    continuity: u32,
    axial_continuity: u32,
}

macro_rules! kernels {
    ($path:path, $spec:expr) => {{
        use $path as k;
        Kernels {
            module: stringify!($path),
            spec: $spec,
            evaluate: k::evaluate,
            blocks: &k::BLOCKS,
            dof_labels: &k::DOF_LABELS,
            dofs: k::DOFS,
            continuity: k::CONTINUITY,
            axial_continuity: k::AXIAL_CONTINUITY,
        }
    }};
}

fn cubic() -> Kernels {
    kernels!(ked_kernels::cubic, ElementSpec::CUBIC)
}
fn quintic() -> Kernels {
    kernels!(ked_kernels::quintic, ElementSpec::QUINTIC)
}
fn septic() -> Kernels {
    kernels!(ked_kernels::septic, ElementSpec::SEPTIC)
}
fn k4() -> Kernels {
    kernels!(hermite_k4, ElementSpec::new(4, 0).unwrap())
}
fn k2_a1() -> Kernels {
    kernels!(hermite_k2_a1, ElementSpec::new(2, 1).unwrap())
}
fn macro_quintic() -> Kernels {
    kernels!(macro_quintic, ElementSpec::QUINTIC)
}

/// The exact element and its blocks, derived once per spec for the whole file.
fn exact(spec: ElementSpec) -> &'static (Element, Vec<Block>) {
    static CACHE: OnceLock<Vec<(Element, Vec<Block>)>> = OnceLock::new();
    let all = CACHE.get_or_init(|| {
        [
            ElementSpec::CUBIC,
            ElementSpec::QUINTIC,
            ElementSpec::SEPTIC,
            ElementSpec::new(4, 0).unwrap(),
            ElementSpec::new(2, 1).unwrap(),
        ]
        .into_iter()
        .map(|s| {
            let e = derive(s).unwrap_or_else(|err| panic!("derive {}: {err}", s.name()));
            let b = blocks(&e);
            (e, b)
        })
        .collect()
    });
    all.iter().find(|(e, _)| e.spec == spec).expect("spec derived")
}

// ---------------------------------------------------------------------------------------
// The macro.

/// The items of `macro_quintic`, as the macro expands them (reparsed from the text of
/// `element_kernels_source!` with the same arguments as `element_kernels!` above).
fn macro_quintic_items() -> Vec<syn::Item> {
    let expanded: syn::File = syn::parse_str(ked_derive::element_kernels_source!(
        continuity = 2,
        axial_continuity = 0,
        module = macro_quintic
    ))
    .expect("the expansion parses");
    let [syn::Item::Mod(module)] = expanded.items.as_slice() else {
        panic!("the expansion is one module")
    };
    assert_eq!(module.ident, "macro_quintic");
    assert!(matches!(module.vis, syn::Visibility::Public(_)));
    module.content.as_ref().expect("an inline module").1.clone()
}

const CHECKED_IN_QUINTIC: &str = include_str!("../../generated/src/quintic.rs");

/// A token stream flattened to comparable strings: groups as their delimiters, string
/// literals by value (`"a"` and `r"a"` are one string), and without the trailing commas
/// that prettyplease adds where it breaks a list over lines (which depends on the
/// indentation, hence differs between a file and the same items inside `mod { }`): the last
/// in a group, and one just before the `>` that closes a list of generic parameters.
fn flat_tokens(ts: proc_macro2::TokenStream, out: &mut Vec<String>) {
    use proc_macro2::{Delimiter, TokenTree};
    let trees: Vec<TokenTree> = ts.into_iter().collect();
    for (i, t) in trees.iter().enumerate() {
        match t {
            TokenTree::Group(g) => {
                let (open, close) = match g.delimiter() {
                    Delimiter::Parenthesis => ("(", ")"),
                    Delimiter::Brace => ("{", "}"),
                    Delimiter::Bracket => ("[", "]"),
                    Delimiter::None => ("<none>", "</none>"),
                };
                out.push(open.into());
                flat_tokens(g.stream(), out);
                out.push(close.into());
            }
            TokenTree::Punct(p) if p.as_char() == ',' && i + 1 == trees.len() => {}
            TokenTree::Punct(p) if p.as_char() == ',' && matches!(trees.get(i + 1), Some(TokenTree::Punct(q)) if q.as_char() == '>') => {}
            TokenTree::Literal(l) => match syn::parse_str::<syn::LitStr>(&l.to_string()) {
                Ok(s) => out.push(format!("{:?}", s.value())),
                Err(_) => out.push(l.to_string()),
            },
            other => out.push(other.to_string()),
        }
    }
}

fn assert_same_tokens(what: &str, a: proc_macro2::TokenStream, b: proc_macro2::TokenStream) {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    flat_tokens(a, &mut x);
    flat_tokens(b, &mut y);
    if let Some(i) = (0..x.len().max(y.len())).find(|&i| x.get(i) != y.get(i)) {
        let around = |v: &[String]| v[i.saturating_sub(8)..(i + 8).min(v.len())].join(" ");
        panic!(
            "{what}: first difference at token {i} of {}/{}:\n  macro: {}\n  other: {}",
            x.len(),
            y.len(),
            around(&x),
            around(&y)
        );
    }
    assert!(x.len() > 1000, "{what}: a whole module of tokens");
}

#[test]
fn macro_quintic_is_the_checked_in_quintic_token_for_token() {
    let items = macro_quintic_items();
    let macro_tokens = quote::quote!(#(#items)*);
    // Against the file on disk…
    let file = syn::parse_file(CHECKED_IN_QUINTIC).expect("quintic.rs parses");
    assert_eq!(items.len(), file.items.len(), "number of items");
    assert_same_tokens("generated/src/quintic.rs", macro_tokens.clone(), file.to_token_stream());
    // …and against the generator's own tokens, before any formatting.
    let element = derive(ElementSpec::QUINTIC).unwrap();
    assert_same_tokens("module_items(quintic)", macro_tokens, ked_codegen::emit::module_items(&element).0);
}

#[test]
fn macro_quintic_formats_to_the_checked_in_file_byte_for_byte() {
    let text = prettyplease::unparse(&syn::File {
        shebang: None,
        attrs: Vec::new(),
        items: macro_quintic_items(),
    });
    // The file is a `//` header, a blank line, and the formatted items.
    let body = CHECKED_IN_QUINTIC.split_once("\n\n").expect("a header").1;
    assert!(CHECKED_IN_QUINTIC[..CHECKED_IN_QUINTIC.len() - body.len()]
        .lines()
        .all(|l| l.is_empty() || l.starts_with("// ")));
    if text != body {
        let line = text.lines().zip(body.lines()).position(|(a, b)| a != b).unwrap_or(0);
        panic!(
            "macro's quintic and generated/src/quintic.rs differ from line {} of the body:\n  macro: {:?}\n  file:  {:?}",
            line + 1,
            text.lines().nth(line),
            body.lines().nth(line)
        );
    }
}

#[test]
fn macro_quintic_has_the_api_of_ked_kernels_quintic() {
    // The same signatures: each typed function coerces to the other's fn-pointer type.
    type M8 = [[f64; 8]; 8];
    type Mass = fn(f64, f64, f64, f64) -> M8;
    let _: [Mass; 2] = [macro_quintic::mass_global, ked_kernels::quintic::mass_global];
    type Gyro = fn(f64, f64, f64, f64, f64) -> M8;
    let _: [Gyro; 2] = [macro_quintic::gyroscopic_global, ked_kernels::quintic::gyroscopic_global];
    type Kd = fn(f64, f64, f64, f64, f64, f64, f64, f64) -> M8;
    let _: [Kd; 2] = [macro_quintic::dynamic_stiffness_global, ked_kernels::quintic::dynamic_stiffness_global];
    type Q = fn(f64, f64, f64, f64, f64, f64, f64, f64, f64, f64) -> [f64; 8];
    let _: [Q; 2] = [macro_quintic::load_global, ked_kernels::quintic::load_global];
    let (a, b) = (macro_quintic(), quintic());
    assert_eq!((a.dofs, a.continuity, a.axial_continuity), (b.dofs, b.continuity, b.axial_continuity));
    assert_eq!(a.dof_labels, b.dof_labels);
    assert_eq!(a.blocks, b.blocks);
}

#[test]
fn macro_modules_describe_their_elements() {
    for k in [k4(), k2_a1(), cubic(), quintic(), septic()] {
        let (element, exact_blocks) = exact(k.spec);
        assert_eq!(k.dofs, k.spec.dofs(), "{}", k.module);
        assert_eq!((k.continuity, k.axial_continuity), (k.spec.continuity, k.spec.axial_continuity), "{}", k.module);
        let labels: Vec<String> = element.dofs.iter().map(|d| d.label()).collect();
        assert_eq!(k.dof_labels, labels, "{}", k.module);
        let names: Vec<&str> = exact_blocks.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(k.blocks, names, "{}", k.module);
    }
    assert_eq!(hermite_k4::DOFS, 12);
    assert_eq!(hermite_k2_a1::DOFS, 10);
}

// ---------------------------------------------------------------------------------------
// Random parameters.

#[derive(Clone, Copy, Debug)]
struct Params {
    l: f64,
    m: f64,
    ea: f64,
    ei: f64,
    thetadot: f64,
    thetaddot: f64,
    theta: f64,
    x1dot: f64,
    y1dot: f64,
    x1ddot: f64,
    y1ddot: f64,
    ax1: f64,
    ay1: f64,
    gx: f64,
    gy: f64,
    /// The axial force P(x) = p0 + p1 x + p2 x² of the geometric stiffness.
    p: [f64; 3],
    /// The station of the interpolation blocks, as a fraction of L.
    xi: f64,
}

impl Params {
    fn value(&self, v: Var) -> f64 {
        match v {
            Var::L => self.l,
            Var::M => self.m,
            Var::EA => self.ea,
            Var::EI => self.ei,
            Var::ThetaDot => self.thetadot,
            Var::ThetaDDot => self.thetaddot,
            Var::X1Dot => self.x1dot,
            Var::Y1Dot => self.y1dot,
            Var::X1DDot => self.x1ddot,
            Var::Y1DDot => self.y1ddot,
            Var::Ax1 => self.ax1,
            Var::Ay1 => self.ay1,
            Var::GravityX => self.gx,
            Var::GravityY => self.gy,
            Var::C => self.theta.cos(),
            Var::S => self.theta.sin(),
            Var::X => self.xi * self.l,
            Var::P0 => self.p[0],
            Var::P1 => self.p[1],
            Var::P2 => self.p[2],
            other => panic!("{} is no kernel input", other.name()),
        }
    }

    /// `p` at these inputs, exactly: every input is the rational its f64 stands for, the
    /// sum is formed in rationals and rounded to f64 once, at the very end.
    fn exact(&self, p: &Poly) -> f64 {
        let mut sum = BigRational::zero();
        for (m, c) in p.terms() {
            let mut t = c.clone();
            for &(v, e) in m.factors() {
                let x = BigRational::from_float(self.value(v)).expect("finite input");
                let x = if e < 0 { x.recip() } else { x };
                t *= num_traits::pow(x, e.unsigned_abs() as usize);
            }
            sum += t;
        }
        rational_to_f64(&sum)
    }

    /// By the symbol names the dispatcher asks for.
    fn by_name(&self, name: &str) -> f64 {
        self.value(Var::from_name(name).unwrap_or_else(|| panic!("unknown input {name}")))
    }
}

/// `10^e` for e uniform in `lo..hi`, with a random sign if `signed`.
fn log_uniform(lo: f64, hi: f64, signed: bool) -> impl Strategy<Value = f64> {
    (lo..hi, any::<bool>()).prop_map(move |(e, neg)| if signed && neg { -(10f64.powf(e)) } else { 10f64.powf(e) })
}

fn params() -> impl Strategy<Value = Params> {
    (
        (
            log_uniform(-3.0, 2.0, false),
            log_uniform(-2.0, 3.0, false),
            log_uniform(2.0, 10.0, false),
            log_uniform(-2.0, 7.0, false),
        ),
        (log_uniform(-3.0, 4.0, true), log_uniform(-3.0, 6.0, true), 0.0..std::f64::consts::TAU),
        (-100.0..100.0f64, -100.0..100.0f64, -1e4..1e4f64, -1e4..1e4f64, -1e4..1e4f64, -1e4..1e4f64),
        (-20.0..20.0f64, -20.0..20.0f64, 0.0..=1.0f64),
        (log_uniform(-3.0, 5.0, true), log_uniform(-3.0, 5.0, true), log_uniform(-3.0, 5.0, true)),
    )
        .prop_map(
            |((l, m, ea, ei), (thetadot, thetaddot, theta), (x1dot, y1dot, x1ddot, y1ddot, ax1, ay1), (gx, gy, xi), (p0, p1, p2))| Params {
                l,
                m,
                ea,
                ei,
                thetadot,
                thetaddot,
                theta,
                x1dot,
                y1dot,
                x1ddot,
                y1ddot,
                ax1,
                ay1,
                gx,
                gy,
                p: [p0, p1, p2],
                xi,
            },
        )
}

// ---------------------------------------------------------------------------------------
// Correctness against the exact derivation.

const TOLERANCE: f64 = 1e-13;

/// The worst errors seen, relative to the scale each was judged against.
#[derive(Clone, Copy, Debug, Default)]
struct Worst {
    /// Matrix and load blocks, relative to the block's largest entry.
    blocks: f64,
    /// Interpolation blocks (`shape_*`), relative to the block's largest entry.
    interpolation: f64,
    /// Interpolation blocks, relative to the scale they are judged against.
    interpolation_judged: f64,
}

/// Σ |term| of `p` at the inputs: the size of what the monomial form of `p` adds up.
fn term_sum(p: &Poly, params: &Params) -> f64 {
    p.terms()
        .map(|(m, c)| {
            m.factors()
                .iter()
                .fold(rational_to_f64(c).abs(), |t, &(v, e)| t * params.value(v).abs().powi(e))
        })
        .sum()
}

/// Every block of `k` against the exact one at `p`.
///
/// A matrix or load block must be within 1e-13 of its largest entry. An interpolation
/// block (`shape_*`, the shape functions at a station x) is a sum of monomials of x/L whose
/// terms cancel near x = L (by up to ~10³ for k ≥ 3), which no f64 evaluation of that
/// form undoes; it is held to 1e-13 of the larger of its largest entry and the entry's
/// Σ |term| (the forward error bound of evaluating the polynomial as written).
fn check_module(k: &Kernels, p: &Params) -> Result<Worst, TestCaseError> {
    let (_, exact_blocks) = exact(k.spec);
    let mut out = vec![f64::NAN; k.dofs * k.dofs];
    let mut worst = Worst::default();
    for block in exact_blocks {
        out.fill(f64::NAN);
        let shape = (k.evaluate)(&block.name, &|name| p.by_name(name), &mut out);
        let (rows, cols) = (block.value.rows(), block.value.cols());
        prop_assert_eq!(shape, Some((rows, cols)), "{}::{} shape", k.module, &block.name);
        let interpolation = block.name.starts_with("shape_");
        let want: Vec<f64> = block.value.entries().iter().map(|e| p.exact(e)).collect();
        let largest = want.iter().fold(0.0f64, |a, w| a.max(w.abs()));
        for (idx, (e, (&w, &got))) in block.value.entries().iter().zip(want.iter().zip(&out)).enumerate() {
            let (i, j) = (idx / cols, idx % cols);
            if e.is_zero() {
                prop_assert!(
                    got.to_bits() == 0,
                    "{}::{}[{i}][{j}] is exactly 0 but the kernel gave {got:e}",
                    k.module,
                    &block.name
                );
                continue;
            }
            let scale = if interpolation { largest.max(term_sum(e, p)) } else { largest };
            let err = (got - w).abs();
            prop_assert!(
                err <= TOLERANCE * scale,
                "{}::{}[{i}][{j}]: kernel {got:e}, exact {w:e}, error {:e} of {scale:e} (block's largest entry {largest:e})",
                k.module,
                &block.name,
                err / scale
            );
            if largest > 0.0 {
                if interpolation {
                    worst.interpolation = worst.interpolation.max(err / largest);
                    worst.interpolation_judged = worst.interpolation_judged.max(err / scale);
                } else {
                    worst.blocks = worst.blocks.max(err / largest);
                }
            }
        }
        // Nothing outside the block was written.
        prop_assert!(
            out[rows * cols..].iter().all(|x| x.is_nan()),
            "{}::{} wrote past its block",
            k.module,
            &block.name
        );
    }
    Ok(worst)
}

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config(96))]

    #[test]
    fn cubic_kernels_match_the_exact_derivation(p in params()) {
        check_module(&cubic(), &p)?;
    }

    #[test]
    fn quintic_kernels_match_the_exact_derivation(p in params()) {
        check_module(&quintic(), &p)?;
    }

    #[test]
    fn septic_kernels_match_the_exact_derivation(p in params()) {
        check_module(&septic(), &p)?;
    }

    #[test]
    fn macro_k4_kernels_match_the_exact_derivation(p in params()) {
        check_module(&k4(), &p)?;
    }

    #[test]
    fn macro_c1_axial_kernels_match_the_exact_derivation(p in params()) {
        check_module(&k2_a1(), &p)?;
    }

    #[test]
    fn macro_quintic_equals_ked_kernels_quintic_bit_for_bit(p in params()) {
        let (a, b) = (macro_quintic(), quintic());
        for name in b.blocks {
            let (mut x, mut y) = ([0.0; 64], [0.0; 64]);
            let value = |n: &str| p.by_name(n);
            prop_assert_eq!((a.evaluate)(name, &value, &mut x), (b.evaluate)(name, &value, &mut y));
            prop_assert!(x.iter().zip(&y).all(|(x, y)| x.to_bits() == y.to_bits()), "{}", name);
        }
    }
}

/// The worst errors over a fixed sample, printed for the record (`--nocapture`).
#[test]
fn worst_errors_are_reported() {
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let strategy = params();
    for k in [cubic(), quintic(), septic(), k4(), k2_a1()] {
        let mut worst = Worst::default();
        for _ in 0..64 {
            let p = strategy.new_tree(&mut runner).unwrap().current();
            let w = check_module(&k, &p).unwrap_or_else(|e| panic!("{e}"));
            worst.blocks = worst.blocks.max(w.blocks);
            worst.interpolation = worst.interpolation.max(w.interpolation);
            worst.interpolation_judged = worst.interpolation_judged.max(w.interpolation_judged);
        }
        println!(
            "{}: worst error {:.1e} of the block's largest entry; interpolation {:.1e} of the largest entry, {:.1e} of max(largest, sum |term|)",
            k.module, worst.blocks, worst.interpolation, worst.interpolation_judged
        );
    }
}

// ---------------------------------------------------------------------------------------
// The dispatcher.

#[test]
fn dispatcher_rejects_unknown_blocks_and_short_buffers() {
    let value = |_: &str| 1.0;
    for k in [cubic(), quintic(), septic(), k4(), k2_a1()] {
        let mut out = vec![0.0; k.dofs * k.dofs];
        for bad in ["", "mass_local", "Mass", "mass_global ", "evaluate", "BLOCKS"] {
            assert_eq!((k.evaluate)(bad, &value, &mut out), None, "{}: {bad:?}", k.module);
        }
        assert_eq!((k.evaluate)("mass", &value, &mut out[..k.dofs * k.dofs - 1]), None, "{}", k.module);
        assert_eq!((k.evaluate)("load_global", &value, &mut out[..k.dofs - 1]), None, "{}", k.module);
        assert_eq!((k.evaluate)("load_global", &value, &mut out[..k.dofs]), Some((k.dofs, 1)), "{}", k.module);
        assert_eq!((k.evaluate)("mass_global", &value, &mut out), Some((k.dofs, k.dofs)), "{}", k.module);
    }
}

#[test]
fn dispatcher_writes_the_typed_function_row_major() {
    let p = Params {
        l: 0.7,
        m: 1.3,
        ea: 2e6,
        ei: 3e2,
        thetadot: 4.0,
        thetaddot: -5.0,
        theta: 0.6,
        x1dot: 0.1,
        y1dot: 0.2,
        x1ddot: 0.3,
        y1ddot: 0.4,
        ax1: 0.5,
        ay1: 0.6,
        gx: 0.0,
        gy: -9.81,
        p: [-30.0, 7.0, -2.0],
        xi: 0.25,
    };
    let (c, s) = (p.theta.cos(), p.theta.sin());
    let typed = ked_kernels::quintic::dynamic_stiffness_global(p.l, p.m, p.ea, p.ei, p.thetadot, p.thetaddot, c, s);
    let mut out = [0.0; 64];
    ked_kernels::quintic::evaluate("dynamic_stiffness_global", &|n| p.by_name(n), &mut out).unwrap();
    for i in 0..8 {
        for j in 0..8 {
            assert_eq!(out[8 * i + j].to_bits(), typed[i][j].to_bits());
        }
    }
}

// ---------------------------------------------------------------------------------------
// The bench baseline.

#[test]
fn gauss_legendre_is_exact_to_degree_2n_minus_1() {
    for n in 1..=12 {
        let rule = baseline::gauss_legendre(n);
        for d in 0..2 * n {
            let got: f64 = rule.iter().map(|&(x, w)| w * x.powi(d as i32)).sum();
            let want = 1.0 / (d as f64 + 1.0);
            assert!((got - want).abs() < 1e-15, "n = {n}, degree {d}: {got} vs {want}");
        }
    }
}

/// The baseline's blocks against the kernels', at random parameters: the bench compares
/// two ways of computing the same thing.
fn check_baseline<const N: usize>(k: &Kernels, p: &Params) -> Result<(), TestCaseError> {
    let base = baseline::Baseline::<N>::new(&exact(k.spec).0);
    let inputs = baseline::Inputs {
        l: p.l,
        m: p.m,
        ea: p.ea,
        ei: p.ei,
        thetadot: p.thetadot,
        thetaddot: p.thetaddot,
        x1dot: p.x1dot,
        y1dot: p.y1dot,
        x1ddot: p.x1ddot,
        y1ddot: p.y1ddot,
        c: p.theta.cos(),
        s: p.theta.sin(),
    };
    let b = base.global_blocks(&inputs);
    let mut out = vec![0.0; N * N];
    let cases: [(&str, &[f64]); 4] = [
        ("mass_global", b.mass.as_slice()),
        ("gyroscopic_global", b.gyroscopic.as_slice()),
        ("dynamic_stiffness_global", b.dynamic_stiffness.as_slice()),
        ("load_global", b.load.as_slice()),
    ];
    for (name, col_major) in cases {
        let (rows, cols) = (k.evaluate)(name, &|n| p.by_name(n), &mut out).unwrap();
        let scale = out[..rows * cols].iter().fold(0.0f64, |a, x| a.max(x.abs()));
        for i in 0..rows {
            for j in 0..cols {
                let (kernel, base) = (out[i * cols + j], col_major[j * rows + i]);
                prop_assert!(
                    (kernel - base).abs() <= 1e-9 * scale,
                    "{}::{name}[{i}][{j}]: kernel {kernel:e}, baseline {base:e} (largest entry {scale:e})",
                    k.module
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(32))]

    #[test]
    fn bench_baseline_computes_the_kernels_blocks(p in params()) {
        check_baseline::<6>(&cubic(), &p)?;
        check_baseline::<8>(&quintic(), &p)?;
        check_baseline::<10>(&septic(), &p)?;
        check_baseline::<12>(&k4(), &p)?;
        check_baseline::<10>(&k2_a1(), &p)?;
    }
}

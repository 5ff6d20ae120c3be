//! The `Element` trait against the modules it stands for (hand-written: the generator writes
//! only `src/`).

use ked_kernels::{cubic, quintic, septic, Cubic, Element, Quintic, Septic};

/// Inputs by symbol name, fixed and away from special values.
fn value(name: &str) -> f64 {
    match name {
        "L" => 0.3,
        "m" => 0.22,
        "EA" => 4.1e6,
        "EI" => 37.0,
        "c" => 0.5f64.cos(),
        "s" => 0.5f64.sin(),
        "x" => 0.17,
        _ => 0.7,
    }
}

/// What generic code sees of an element: its constants and a block evaluated by name.
fn generic<E: Element>(block: &str) -> (usize, u32, Vec<String>, Vec<f64>) {
    let mut out = vec![0.0; E::DOFS * E::DOFS];
    let (rows, cols) = E::evaluate(block, &value, &mut out).expect("a known block");
    out.truncate(rows * cols);
    (E::DOFS, E::CONTINUITY, E::DOF_LABELS.iter().map(|s| s.to_string()).collect(), out)
}

#[test]
fn the_trait_is_the_module() {
    let flat = |m: &[[f64; 6]]| m.iter().flatten().copied().collect::<Vec<f64>>();
    let (dofs, k, labels, mass) = generic::<Cubic>("mass_global");
    assert_eq!((dofs, k, Cubic::NAME, Cubic::AXIAL_CONTINUITY), (cubic::DOFS, cubic::CONTINUITY, "cubic", cubic::AXIAL_CONTINUITY));
    assert_eq!(labels, cubic::DOF_LABELS);
    assert_eq!(mass, flat(&cubic::mass_global(value("L"), value("m"), value("c"), value("s"))));
    assert_eq!(Cubic::BLOCKS, cubic::BLOCKS);

    let (dofs, k, labels, stiffness) = generic::<Quintic>("stiffness");
    assert_eq!((dofs, k, Quintic::NAME), (quintic::DOFS, quintic::CONTINUITY, "quintic"));
    assert_eq!(labels, quintic::DOF_LABELS);
    let typed: Vec<f64> = quintic::stiffness(value("L"), value("EA"), value("EI")).iter().flatten().copied().collect();
    assert_eq!(stiffness, typed);
    assert_eq!(Quintic::BLOCKS, quintic::BLOCKS);

    let (dofs, k, labels, mass) = generic::<Septic>("mass");
    assert_eq!((dofs, k, Septic::NAME), (septic::DOFS, septic::CONTINUITY, "septic"));
    assert_eq!(labels, septic::DOF_LABELS);
    let typed: Vec<f64> = septic::mass(value("L"), value("m")).iter().flatten().copied().collect();
    assert_eq!(mass, typed);
    assert_eq!(Septic::BLOCKS, septic::BLOCKS);
}

/// DOFs = 2 (k + 1) transverse + 2 axial, for every order, through the trait alone.
#[test]
fn generic_code_sees_every_order() {
    fn dofs_rule<E: Element>() -> bool {
        E::DOFS == 2 * (E::CONTINUITY as usize + 1) + 2 && E::DOF_LABELS.len() == E::DOFS
    }
    assert!(dofs_rule::<Cubic>() && dofs_rule::<Quintic>() && dofs_rule::<Septic>());
    let mut small = [0.0; 4];
    assert_eq!(Quintic::evaluate("mass", &value, &mut small), None, "too small an output is refused");
    let mut out = [0.0; 100];
    assert_eq!(Quintic::evaluate("no_such_block", &value, &mut out), None);
}

/// The README's example.
#[test]
fn readme_example() {
    fn mass_trace<E: Element>(l: f64, m: f64) -> f64 {
        let mut out = vec![0.0; E::DOFS * E::DOFS];
        let value = |name: &str| match name {
            "L" => l,
            "m" => m,
            _ => 0.0,
        };
        E::evaluate("mass", &value, &mut out).expect("every element has a mass block");
        (0..E::DOFS).map(|i| out[i * E::DOFS + i]).sum()
    }
    assert!(mass_trace::<Quintic>(0.3, 0.22) > 0.0);
    let m = quintic::mass_global(0.3, 0.22, 0.5f64.cos(), 0.5f64.sin());
    assert_eq!(m.len(), quintic::DOFS);
}

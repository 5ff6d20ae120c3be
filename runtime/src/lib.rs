//! ked-runtime: kineto-elastodynamic simulation of planar mechanisms with flexible links.
//!
//! The modules are layers, each importing only those below it (`docs/architecture.md`, checked
//! by `tests/layers.rs`): scene ► rigid kinematics and inverse dynamics ► elastic model ►
//! run ► results ► outputs ► analyses. The entry points: [`scene::Scene::load`],
//! [`simulate::System::new`] and [`simulate::run`], [`outputs::write_all`]; the analyses
//! [`modes::modes`], [`effects::contributions`], [`study::study`], [`periodic`],
//! [`transient::write_transient`]; their errors [`error::Error`] and those of each stage.
//! Without default features (`cli`, the `ked` binary's clap, indicatif and `ked-codegen`)
//! the library has none of the binary's dependencies.

pub mod assembly;
pub mod axial_force;
pub mod buckling;
pub mod checks;
pub mod conditioning;
pub mod constraints;
pub mod effects;
pub mod error;
pub mod integrators;
pub mod inverse_dynamics;
pub mod kinematics;
pub mod link_field;
pub mod linkage_dynamics;
pub mod linkage_kinematics;
pub mod linkage_outputs;
pub mod mechanism_svg;
pub mod modes;
pub mod output_dir;
pub mod outputs;
pub mod periodic;
pub mod plot;
pub mod progress;
pub mod report;
pub mod rigid_fe;
pub mod scene;
pub mod simulate;
pub mod spin;
pub mod steady_state;
pub mod study;
pub mod synthesis;
pub mod thesis_errata;
pub mod topology;
pub mod transient;
pub mod units;
pub mod vtk;

/// A number as a message shows it: the shortest text that reads back to it (`1e-200`, not
/// two hundred zeros; `0.1778`, not `0.17779999999999999`), whole numbers without a decimal
/// point.
pub(crate) fn short_number(x: f64) -> String {
    let s = format!("{x:?}");
    s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
}

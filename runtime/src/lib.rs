//! ked-runtime: kineto-elastodynamic simulation of planar mechanisms with flexible links.
//!
//! The modules are layers, each importing only those below it (`docs/architecture.md`, checked
//! by `tests/layers.rs`): scene ► rigid kinematics and inverse dynamics ► elastic model ►
//! run ► results ► outputs ► analyses. Without default features (`cli`, the `ked` binary's
//! clap, indicatif and `ked-codegen`) the library has none of the binary's dependencies.
//!
//! # The public API
//!
//! What an embedder (the `ked` binary, the Python package, the `tests/` crate) uses:
//!
//! - **Scenes:** [`scene::Scene`] (`load`, `parse`, `validate`; its fields are the tables of
//!   the scene file) and [`scene::SceneError`]; the linkage as data, [`topology`].
//! - **A run:** [`simulate::System::new`] and [`simulate::run`] (to the steady state by
//!   integration), [`steady_state::run`] (the run of `ked run`: checks, the scene's method,
//!   the Floquet report, warnings), [`periodic`] (shooting, Floquet, stability maps), the
//!   checks before a run [`checks`] and [`conditioning`]; [`progress::Progress`] for long calls.
//! - **Rigid mechanisms:** [`kinematics`], [`inverse_dynamics`], [`linkage_kinematics`],
//!   [`linkage_dynamics`], [`rigid_fe`] (`ked forces`).
//! - **The elastic model:** [`assembly`] (the model and the kernels' blocks assembled),
//!   [`axial_force`], and the integrators, generic over [`integrators::Dynamics`].
//! - **Analyses:** [`modes::modes`], [`effects::contributions`], [`study::study`],
//!   [`transient::write_transient`], [`synthesis`], [`linkage_outputs`], [`thesis_errata`].
//! - **Outputs:** [`outputs::write_all`] and [`output_dir`] (where ked may write).
//! - **Errors:** [`error::Error`] and those of each stage ([`simulate::RunError`],
//!   [`periodic::PeriodicError`], [`steady_state::SteadyStateError`], …).
//!
//! Internal to the crate: the strain field along a link and buckling (read through the run's
//! results), the constraint elimination, the spin check, the unit parser (read through the
//! scene), and the writers of charts, the report, SVG and VTK (read through
//! [`outputs::write_all`]).

pub mod assembly;
pub mod axial_force;
pub(crate) mod buckling;
pub mod checks;
pub mod conditioning;
pub(crate) mod constraints;
pub mod effects;
pub mod error;
pub mod integrators;
pub mod inverse_dynamics;
pub mod kinematics;
pub(crate) mod link_field;
pub mod linkage_dynamics;
pub mod linkage_kinematics;
pub mod linkage_outputs;
pub(crate) mod mechanism_svg;
pub mod modes;
pub mod motion;
pub mod output_dir;
pub mod outputs;
pub mod periodic;
pub(crate) mod plot;
pub mod progress;
pub(crate) mod report;
pub mod rigid_fe;
pub mod scene;
pub mod simulate;
pub(crate) mod spin;
pub mod steady_state;
pub mod study;
pub mod synthesis;
pub mod thesis_errata;
pub mod topology;
pub mod transient;
pub(crate) mod units;
pub(crate) mod vtk;

/// A number as a message shows it: the shortest text that reads back to it (`1e-200`, not
/// two hundred zeros; `0.1778`, not `0.17779999999999999`), whole numbers without a decimal
/// point.
pub(crate) fn short_number(x: f64) -> String {
    let s = format!("{x:?}");
    s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
}

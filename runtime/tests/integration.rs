//! One test binary for the crate's integration tests (linking one binary instead of one per
//! file keeps CI's test compilation short). Each module is one former test file; run one with
//! e.g. `cargo test --release -p ked-runtime --test integration bad_input::`.

mod bad_input;
mod bundled_scenes;
mod layers;
mod linkage_runs;
mod linkages;
mod low_speed;
mod periodic;
mod reference_agreement;
mod thesis_scene;
mod transient_cli;
mod visual_outputs;

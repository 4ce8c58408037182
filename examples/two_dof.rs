//! The paper's 2DOF arm at rest:
//! `cargo run --example two_dof -- [A_BASE_FLEX A_BASE_EXT A_OUTER_FLEX A_OUTER_EXT]`.
mod common;

fn main() -> std::process::ExitCode {
    common::run("two-dof", &[0.8, 0.2, 0.3, 0.6])
}

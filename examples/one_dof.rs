//! The paper's 1DOF arm at rest: `cargo run --example one_dof -- [A_FLEXOR A_EXTENSOR]`.
mod common;

fn main() -> std::process::ExitCode {
    common::run("one-dof", &[1.0, 0.0])
}

//! Records where the binary came from, for the provenance of every result file: the git commit
//! of the checkout (with `-modified` if its tracked files differ from it, or "not a git
//! checkout") and the build profile.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    // Only this package's own checkout: not a repository that happens to hold it (a vendored
    // or registry copy inside someone else's tree).
    let manifest_dir = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default();
    let own_checkout = git(&["rev-parse", "--show-toplevel"]).is_some_and(|top| {
        std::fs::canonicalize(top).ok() == std::fs::canonicalize(&manifest_dir).ok()
    });
    let commit = match git(&["rev-parse", "HEAD"]).filter(|_| own_checkout) {
        Some(commit) => {
            let modified = git(&[
                "--no-optional-locks",
                "status",
                "--porcelain",
                "--untracked-files=no",
            ])
            .is_some_and(|s| !s.is_empty());
            if modified {
                format!("{commit}-modified")
            } else {
                commit
            }
        }
        None => "not a git checkout".to_string(),
    };
    println!("cargo:rustc-env=RAPIER_MUSCLES_GIT_COMMIT={commit}");
    let profile = std::env::var("PROFILE").unwrap_or_else(|_| "unknown".into());
    let opt_level = std::env::var("OPT_LEVEL").unwrap_or_else(|_| "unknown".into());
    println!("cargo:rustc-env=RAPIER_MUSCLES_BUILD_PROFILE={profile} (opt-level {opt_level})");
    // A new commit, a staged change or an edited source file is a new provenance. Only paths
    // that exist: cargo reruns a script whose watched path is missing on every build.
    for path in [".git/HEAD", ".git/index", ".git/refs", "src", "Cargo.toml"] {
        if std::path::Path::new(path).exists() {
            println!("cargo:rerun-if-changed={path}");
        }
    }
}

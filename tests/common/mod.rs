//! Helpers shared by the root package's integration tests.
#![allow(dead_code)] // each test crate uses a different subset

#[allow(unused_imports)] // each test crate uses a different subset
pub use kanegen_testkit::{Lcg, scratch};

/// Run the `kanegen` binary built for these tests: (exit code, stdout, stderr).
pub fn kanegen(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_kanegen"))
        .args(args)
        .output()
        .expect("the kanegen binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

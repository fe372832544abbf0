//! Generates `models/*.toml` into `OUT_DIR` (and prints the `cargo:rerun-if-changed` lines).

fn main() -> Result<(), kanegen_codegen::Error> {
    kanegen_codegen::Builder::new().compile().map(drop)
}

//! Generates the Rust code of every model in `models/` into `OUT_DIR`, through the same
//! public builder a downstream crate's `build.rs` uses.

fn main() {
    if let Err(e) = kanegen_codegen::Builder::new()
        .models_dir("models")
        .compile()
    {
        eprintln!("error: kanegen could not generate the models:\n{e}");
        std::process::exit(1);
    }
}

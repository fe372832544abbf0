//! README.md's tables that are generated: the key table between `<!-- keys:begin -->`
//! and `<!-- keys:end -->` must be what `kanegen_core::schema::markdown_table` prints
//! now. `KANEGEN_BLESS=1 cargo test -p kanegen-core --test readme_tables` rewrites it.

use std::path::Path;

const BEGIN: &str = "<!-- keys:begin -->\n";
const END: &str = "<!-- keys:end -->";

#[test]
fn readme_key_table_is_the_schemas() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md");
    let readme = std::fs::read_to_string(&path).unwrap();
    let start = readme
        .find(BEGIN)
        .expect("README.md has <!-- keys:begin -->")
        + BEGIN.len();
    let end = start
        + readme[start..]
            .find(END)
            .expect("README.md has <!-- keys:end --> after <!-- keys:begin -->");
    let now = kanegen_core::schema::markdown_table();
    if readme[start..end] == now {
        return;
    }
    if std::env::var_os("KANEGEN_BLESS").is_some() {
        let updated = format!("{}{now}{}", &readme[..start], &readme[end..]);
        std::fs::write(&path, updated).unwrap();
        return;
    }
    panic!(
        "README.md's key table (between {BEGIN:?} and {END:?}) differs from the schema \
         (core/src/schema.rs); refresh it with\n  \
         KANEGEN_BLESS=1 cargo test -p kanegen-core --test readme_tables\n\
         and review the diff. Now:\n{now}"
    );
}

//! The documentation's tables that the key schema prints: the key table of docs/limits.md
//! between `<!-- keys:begin -->` and `<!-- keys:end -->` must be what
//! `kanegen_core::schema::markdown_table` prints now.
//! `KANEGEN_BLESS=1 cargo test -p kanegen-core --test key_table` rewrites it.

use std::path::Path;

const BEGIN: &str = "<!-- keys:begin -->\n";
const END: &str = "<!-- keys:end -->";

#[test]
fn readme_key_table_is_the_schemas() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/limits.md");
    let readme = std::fs::read_to_string(&path).unwrap();
    let start = readme
        .find(BEGIN)
        .expect("docs/limits.md has <!-- keys:begin -->")
        + BEGIN.len();
    let end = start
        + readme[start..]
            .find(END)
            .expect("docs/limits.md has <!-- keys:end --> after <!-- keys:begin -->");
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
        "docs/limits.md's key table (between {BEGIN:?} and {END:?}) differs from the schema \
         (core/src/schema.rs); refresh it with\n  \
         KANEGEN_BLESS=1 cargo test -p kanegen-core --test key_table\n\
         and review the diff. Now:\n{now}"
    );
}

//! Tables in README.md and docs/ that a kanegen command prints stand between markers and
//! must equal what the command prints now:
//!
//! ```text
//! <!-- begin: kanegen <arguments> -->
//! … exactly the standard output of `kanegen <arguments>` …
//! <!-- end -->
//! ```
//!
//! A command that prints plain text rather than Markdown may have its output inside a
//! fence in the block (the block's first line ```` ```text ````, its last ```` ``` ````): then
//! the text inside the fence must equal the output.
//!
//! Each distinct command runs once, all of them at the same time, as the binary this
//! package builds, from the repository root. Only deterministic output goes between
//! markers (no wall times: those stay measured text with their command and date).
//! `KANEGEN_BLESS=1 cargo test --release --test docs_tables` rewrites the blocks; review
//! the diff. Debug builds skip the comparison (unoptimised, the campaigns take many
//! minutes): the suite's command is `cargo test --workspace --release`.

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::{Command, Stdio};

use common::{markdown_files, root};

const BLESS: &str = "KANEGEN_BLESS=1 cargo test --release --test docs_tables";
const BEGIN: &str = "<!-- begin: ";
const END: &str = "<!-- end -->";

/// One generated block of a Markdown text.
#[derive(Debug, PartialEq)]
struct Block {
    /// The arguments after `kanegen`.
    args: Vec<String>,
    /// Byte range of the content (the lines between the markers, each with its newline).
    content: std::ops::Range<usize>,
    /// Line of the begin marker (1-based).
    line: usize,
}

/// The blocks of `text`. Markers inside fenced code outside a block are examples, not
/// blocks; inside a block every line up to the end marker is content (fences included).
fn blocks(text: &str) -> Result<Vec<Block>, String> {
    let mut out = Vec::new();
    let mut open: Option<(Vec<String>, usize, usize)> = None;
    let mut fence = false;
    let mut offset = 0;
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let t = line.trim();
        let next = offset + line.len();
        match &open {
            Some((args, start, at)) => {
                if t == END {
                    out.push(Block {
                        args: args.clone(),
                        content: *start..offset,
                        line: *at,
                    });
                    open = None;
                } else if t.starts_with(BEGIN) {
                    return Err(format!(
                        "line {}: a begin marker inside the block of line {at}",
                        i + 1
                    ));
                }
            }
            None if t.starts_with("```") || t.starts_with("~~~") => fence = !fence,
            None if fence => {}
            None if t.starts_with(BEGIN) => {
                let command = t[BEGIN.len()..]
                    .strip_suffix("-->")
                    .ok_or_else(|| format!("line {}: a begin marker must end with -->", i + 1))?;
                let mut words = command.split_whitespace().map(str::to_string);
                if words.next().as_deref() != Some("kanegen") {
                    return Err(format!(
                        "line {}: the command must start with `kanegen`",
                        i + 1
                    ));
                }
                open = Some((words.collect(), next, i + 1));
            }
            None if t == END => {
                return Err(format!("line {}: an end marker without a begin", i + 1));
            }
            None => {}
        }
        offset = next;
    }
    match open {
        Some((_, _, at)) => Err(format!("the block of line {at} has no end marker {END}")),
        None => Ok(out),
    }
}

/// Runs every distinct command at once and returns their standard outputs.
fn run_all(commands: &[Vec<String>]) -> BTreeMap<Vec<String>, String> {
    let started = std::time::Instant::now();
    let children: Vec<_> = commands
        .iter()
        .map(|args| {
            let child = Command::new(env!("CARGO_BIN_EXE_kanegen"))
                .args(args)
                .current_dir(root())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap_or_else(|e| panic!("kanegen {}: {e}", args.join(" ")));
            (args.clone(), child)
        })
        .collect();
    children
        .into_iter()
        .map(|(args, child)| {
            let out = child.wait_with_output().unwrap();
            assert!(
                out.status.success(),
                "kanegen {} failed ({}): {}",
                args.join(" "),
                out.status,
                String::from_utf8_lossy(&out.stderr)
            );
            eprintln!(
                "kanegen {}: finished {:.1} s after the start of all",
                args.join(" "),
                started.elapsed().as_secs_f64()
            );
            let text = String::from_utf8(out.stdout).expect("UTF-8 output");
            (args, text)
        })
        .collect()
}

/// `output` as the block `docs` holds it: inside a ```` ```text ```` fence when the block
/// is fenced, as it is otherwise.
fn in_form_of(docs: &str, output: &str) -> String {
    if docs.starts_with("```text\n") {
        let newline = if output.ends_with('\n') { "" } else { "\n" };
        format!("```text\n{output}{newline}```\n")
    } else {
        output.to_string()
    }
}

fn first_difference(docs: &str, now: &str) -> String {
    for (i, (a, b)) in docs.lines().zip(now.lines()).enumerate() {
        if a != b {
            return format!("line {} of the block:\n    docs: {a}\n    now:  {b}", i + 1);
        }
    }
    format!(
        "lengths differ: {} lines in the docs, {} now",
        docs.lines().count(),
        now.lines().count()
    )
}

#[test]
fn docs_tables_equal_what_their_commands_print() {
    let files: Vec<(PathBuf, String, Vec<Block>)> = markdown_files()
        .into_iter()
        .map(|f| {
            let text = std::fs::read_to_string(&f).unwrap();
            let b = blocks(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            (f, text, b)
        })
        .collect();
    let mut commands: Vec<Vec<String>> = files
        .iter()
        .flat_map(|(_, _, b)| b.iter().map(|b| b.args.clone()))
        .collect();
    commands.sort();
    commands.dedup();
    assert!(
        commands.len() >= 2,
        "the docs should hold the generated tables of `kanegen stability --markdown` and \
         `kanegen validate-frequencies`; found {commands:?}"
    );
    if cfg!(debug_assertions) {
        eprintln!(
            "docs_tables: skipped in a debug build ({} commands); run `cargo test --release \
             --test docs_tables`",
            commands.len()
        );
        return;
    }
    let outputs = run_all(&commands);
    let bless = std::env::var_os("KANEGEN_BLESS").is_some_and(|v| v == "1");
    let mut stale = Vec::new();
    for (file, text, found) in &files {
        let name = file
            .strip_prefix(root())
            .unwrap_or(file)
            .display()
            .to_string();
        let mut new_text = text.clone();
        // From the last block to the first, so that earlier ranges stay valid.
        for b in found.iter().rev() {
            let docs = &text[b.content.clone()];
            let now = &in_form_of(docs, &outputs[&b.args]);
            if docs != now {
                stale.push(format!(
                    "{name}:{}: the block of `kanegen {}` differs from its output, {}",
                    b.line,
                    b.args.join(" "),
                    first_difference(docs, now)
                ));
                new_text.replace_range(b.content.clone(), now);
            }
        }
        if bless && new_text != *text {
            std::fs::write(file, new_text).unwrap();
        }
    }
    if !bless {
        assert!(
            stale.is_empty(),
            "{}\n\nrefresh with `{BLESS}` and review the diff",
            stale.join("\n")
        );
    }
}

/// The operation-count table of docs/performance.md is put together from
/// `kanegen inspect <model> --json` of several models (fields `dof` and `rhs`), so it has no
/// one command to stand between markers: each of its rows must equal those fields.
#[test]
fn operation_count_table_equals_inspect_json() {
    const HEADER: &str = "| model | DOF | specialised | unspecialised | ratio |";
    let path = root().join("docs/performance.md");
    let text = std::fs::read_to_string(&path).unwrap();
    let start = text
        .find(HEADER)
        .expect("docs/performance.md: the operation-count table");
    let rows: Vec<&str> = text[start..]
        .lines()
        .skip(2)
        .take_while(|l| l.starts_with("| "))
        .collect();
    assert!(
        rows.len() >= 3,
        "the operation-count table has rows: {rows:?}"
    );
    let mut new_text = text.clone();
    let mut stale = Vec::new();
    for row in rows {
        let model = row.split('|').nth(1).unwrap().trim();
        let out = Command::new(env!("CARGO_BIN_EXE_kanegen"))
            .args(["inspect", model, "--json"])
            .current_dir(root())
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "kanegen inspect {model} --json failed"
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let rhs = &v["rhs"];
        let now = format!(
            "| {model} | {} | {} | {} | {:.2}× |",
            v["dof"],
            rhs["specialised"]["total"],
            rhs["unspecialised"]["total"],
            rhs["ratio"].as_f64().unwrap()
        );
        if row != now {
            stale.push(format!(
                "docs/performance.md:\n    docs: {row}\n    now:  {now}"
            ));
            new_text = new_text.replacen(row, &now, 1);
        }
    }
    if std::env::var_os("KANEGEN_BLESS").is_some_and(|v| v == "1") {
        if new_text != text {
            std::fs::write(&path, new_text).unwrap();
        }
    } else {
        assert!(
            stale.is_empty(),
            "the operation-count table differs from `kanegen inspect <model> --json`:\n{}\n\n\
             refresh with `{BLESS}` and review the diff",
            stale.join("\n")
        );
    }
}

#[test]
fn blocks_are_found_between_markers() {
    let text = "intro\n```\n<!-- begin: kanegen example -->\n```\n\
                <!-- begin: kanegen stability --markdown -->\n| a |\n```text\nx\n```\n<!-- end -->\n\
                tail\n";
    let found = blocks(text).unwrap();
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].args, ["stability", "--markdown"]);
    assert_eq!(&text[found[0].content.clone()], "| a |\n```text\nx\n```\n");
    assert_eq!(found[0].line, 5);
    assert!(blocks("<!-- begin: kanegen list -->\n| a |\n").is_err());
    assert!(blocks("<!-- begin: cargo run -->\n<!-- end -->\n").is_err());
    assert!(blocks("<!-- end -->\n").is_err());
    let empty = "<!-- begin: kanegen list -->\n<!-- end -->\n";
    assert_eq!(blocks(empty).unwrap()[0].content, 29..29);
}

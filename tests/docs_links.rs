//! Every relative link and image in README.md and docs/ must resolve: the file must exist,
//! and a `#anchor` must name a heading of the target page (GitHub's rule: lower case,
//! spaces to `-`, punctuation dropped, `-1`, `-2`, … for repeated headings). Links inside
//! code (fenced blocks, `inline code`) are not links and are not checked.
//!
//! Also: the README's two commands are the ones CI runs (`.ci/run`).

mod common;

use std::collections::BTreeSet;
use std::path::Path;

use common::{markdown_files, root};

/// The lines of `text` outside fenced code blocks, with their line numbers (1-based).
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut fence: Option<&str> = None;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        let marker = ["```", "~~~"].into_iter().find(|m| t.starts_with(m));
        match (fence, marker) {
            (None, Some(m)) => fence = Some(m),
            (Some(f), Some(m)) if f == m && t.trim_end().trim_start_matches(m).is_empty() => {
                fence = None;
            }
            (None, None) => out.push((i + 1, line)),
            _ => {}
        }
    }
    out
}

/// `line` without its inline code spans.
fn without_code_spans(line: &str) -> String {
    let mut out = String::new();
    let mut rest = line;
    while let Some(start) = rest.find('`') {
        out.push_str(&rest[..start]);
        let ticks = rest[start..].chars().take_while(|&c| c == '`').count();
        let after = &rest[start + ticks..];
        let close = "`".repeat(ticks);
        match after.find(&close) {
            Some(end) => rest = &after[end + ticks..],
            None => {
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

/// The targets of `[text](target)`, `![alt](target)`, `<img src="target">` and
/// `[label]: target` on one line (code spans removed).
fn link_targets(line: &str) -> Vec<String> {
    let line = without_code_spans(line);
    let mut targets = Vec::new();
    let mut rest = line.as_str();
    while let Some(i) = rest.find("](") {
        let after = &rest[i + 2..];
        let mut depth = 0usize;
        let mut end = after.len();
        for (j, c) in after.char_indices() {
            match c {
                '(' => depth += 1,
                ')' if depth == 0 => {
                    end = j;
                    break;
                }
                ')' => depth -= 1,
                _ => {}
            }
        }
        let target = after[..end].trim();
        // `(path "title")` and `(<path>)`.
        let target = target.split_whitespace().next().unwrap_or("");
        targets.push(target.trim_matches(['<', '>']).to_string());
        rest = &after[end.min(after.len())..];
    }
    let mut rest = line.as_str();
    while let Some(i) = rest.find("src=\"") {
        let after = &rest[i + 5..];
        let end = after.find('"').unwrap_or(after.len());
        targets.push(after[..end].to_string());
        rest = &after[end..];
    }
    let t = line.trim_start();
    if t.starts_with('[')
        && let Some(j) = t.find("]:")
        && !t[..j].contains("](")
        && let Some(target) = t[j + 2..].split_whitespace().next()
    {
        targets.push(target.to_string());
    }
    targets
}

/// GitHub's anchor for a heading text.
fn slug(heading: &str) -> String {
    let text = without_code_spans_keeping_text(heading);
    text.trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            '-' | '_' => Some(c),
            c if c.is_alphanumeric() => Some(c),
            _ => None,
        })
        .collect()
}

/// Inline markup of a heading reduced to its text: code spans keep their content, links
/// their text.
fn without_code_spans_keeping_text(heading: &str) -> String {
    let mut s = heading.replace('`', "");
    while let (Some(open), Some(mid)) = (s.find('['), s.find("](")) {
        let Some(close) = s[mid..].find(')').map(|c| mid + c) else {
            break;
        };
        if open > mid {
            break;
        }
        s = format!("{}{}{}", &s[..open], &s[open + 1..mid], &s[close + 1..]);
    }
    s
}

/// The anchors of every heading of a Markdown text.
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    for (_, line) in prose_lines(text) {
        let t = line.trim_start();
        let hashes = t.chars().take_while(|&c| c == '#').count();
        if !(1..=6).contains(&hashes) || !t[hashes..].starts_with(' ') {
            continue;
        }
        let base = slug(t[hashes..].trim().trim_end_matches('#'));
        let mut anchor = base.clone();
        let mut n = 0;
        while seen.contains(&anchor) {
            n += 1;
            anchor = format!("{base}-{n}");
        }
        seen.insert(anchor);
    }
    seen
}

fn is_external(target: &str) -> bool {
    target.contains("://") || target.starts_with("mailto:")
}

/// Every broken relative link of `file`, as messages.
fn broken_links(file: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(file).unwrap();
    let name = file
        .strip_prefix(root())
        .unwrap_or(file)
        .display()
        .to_string();
    let dir = file.parent().unwrap();
    let mut broken = Vec::new();
    for (n, line) in prose_lines(&text) {
        for target in link_targets(line) {
            if target.is_empty() || is_external(&target) {
                continue;
            }
            let (path, anchor) = target.split_once('#').unwrap_or((&target, ""));
            let resolved = if path.is_empty() {
                file.to_path_buf()
            } else {
                dir.join(path)
            };
            if !resolved.exists() {
                broken.push(format!(
                    "{name}:{n}: `{target}`: no file {}",
                    resolved.display()
                ));
                continue;
            }
            if anchor.is_empty() {
                continue;
            }
            if resolved.extension().is_none_or(|e| e != "md") {
                broken.push(format!(
                    "{name}:{n}: `{target}`: an anchor into a non-Markdown file"
                ));
                continue;
            }
            let target_text = std::fs::read_to_string(&resolved).unwrap();
            if !anchors(&target_text).contains(anchor) {
                broken.push(format!(
                    "{name}:{n}: `{target}`: no heading with anchor `#{anchor}` in {}",
                    resolved.strip_prefix(root()).unwrap_or(&resolved).display()
                ));
            }
        }
    }
    broken
}

#[test]
fn every_relative_link_and_image_resolves() {
    let files = markdown_files();
    assert!(files.len() >= 3, "README.md and docs/*.md: {files:?}");
    let broken: Vec<String> = files.iter().flat_map(|f| broken_links(f)).collect();
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_readme_commands_are_the_ones_ci_runs() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let ci = std::fs::read_to_string(root().join(".ci/run")).unwrap();
    for command in [
        "cargo test --workspace --release",
        "cargo run --release -- demo",
    ] {
        assert!(
            readme.contains(&format!("\n{command} ")),
            "README.md's two commands must include `{command}`"
        );
        assert!(
            ci.lines().any(|l| l.trim_start().starts_with(command)),
            ".ci/run must run the README's `{command}`"
        );
    }
}

#[test]
fn the_readme_python_install_is_the_one_ci_runs() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let ci = std::fs::read_to_string(root().join(".ci/run")).unwrap();
    assert!(
        readme.contains("\npip install ./python "),
        "README.md: `pip install ./python`"
    );
    assert!(
        ci.lines()
            .any(|l| l.contains("/pip install") && l.contains(" ./python ")),
        ".ci/run must install the package as the README says: pip install ./python"
    );
}

#[test]
fn the_checker_finds_what_it_should() {
    assert_eq!(
        slug("Model files by path, `generate`, `--set`"),
        "model-files-by-path-generate---set"
    );
    assert_eq!(
        slug("Kane 1987 beam against SymPy/PyDy, end to end"),
        "kane-1987-beam-against-sympypydy-end-to-end"
    );
    assert_eq!(
        slug("Run-time parameters: `[parameters] runtime`"),
        "run-time-parameters-parameters-runtime"
    );
    assert_eq!(
        slug("The paper's Table 2 (a = 1 m)"),
        "the-papers-table-2-a--1-m"
    );
    let a = anchors("# A\n\n```\n# not a heading\n```\n## A\n### b_c\n");
    assert_eq!(
        a,
        ["a", "a-1", "b_c"].iter().map(|s| s.to_string()).collect()
    );
    assert_eq!(
        link_targets("see [x](a.md#b), ![i](p.svg \"t\"), `[no](code.md)` and <img src=\"q.png\">"),
        ["a.md#b", "p.svg", "q.png"]
    );
    assert_eq!(link_targets("[ref]: docs/x.md"), ["docs/x.md"]);
    assert!(link_targets("(docs/physics.md §8) [not a link]").is_empty());
}

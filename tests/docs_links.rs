//! The README and docs/*.md link only to files that exist, and the README stays a front page.
use std::path::{Path, PathBuf};

/// The README links out rather than holding everything itself.
const README_MAX_LINES: usize = 160;

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn documents() -> Vec<PathBuf> {
    let mut files = vec![repo().join("README.md")];
    for entry in std::fs::read_dir(repo().join("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|ext| ext == "md") {
            files.push(path);
        }
    }
    files.sort();
    files
}

/// The targets of a Markdown text's inline links and images, `[text](target)`.
fn link_targets(text: &str) -> Vec<String> {
    let mut targets = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find("](") {
        rest = &rest[start + 2..];
        let Some(end) = rest.find(')') else { break };
        // A title (`[t](path "title")`) follows the target after a space.
        let target = rest[..end].split_whitespace().next().unwrap_or("");
        targets.push(target.to_owned());
        rest = &rest[end..];
    }
    targets
}

/// A link within the repository: not a URL, not an anchor of the same page.
fn relative_path(target: &str) -> Option<&str> {
    let external = target.contains("://") || target.starts_with("mailto:");
    let path = target.split('#').next().unwrap_or("");
    (!external && !path.is_empty()).then_some(path)
}

#[test]
fn every_relative_link_points_to_an_existing_file() {
    let mut broken = Vec::new();
    for document in documents() {
        let text = std::fs::read_to_string(&document).unwrap();
        let dir = document.parent().unwrap();
        for target in link_targets(&text) {
            if let Some(path) = relative_path(&target) {
                if !dir.join(path).exists() {
                    broken.push(format!("{}: {target}", document.display()));
                }
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_readme_is_short() {
    let lines = std::fs::read_to_string(repo().join("README.md"))
        .unwrap()
        .lines()
        .count();
    assert!(
        lines <= README_MAX_LINES,
        "README.md has {lines} lines, at most {README_MAX_LINES}"
    );
}

#[test]
fn the_link_parser_reads_links_images_and_titles() {
    let text = "see [a](docs/a.md#x), ![b](b.png \"t\") and [c](https://e.org) [d](#top)";
    let targets = link_targets(text);
    assert_eq!(
        targets,
        ["docs/a.md#x", "b.png", "https://e.org", "#top"].map(String::from)
    );
    let paths: Vec<_> = targets.iter().filter_map(|t| relative_path(t)).collect();
    assert_eq!(paths, ["docs/a.md", "b.png"]);
}

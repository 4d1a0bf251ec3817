//! The documentation stays in step with the code: the pipeline table in docs/design.md ("2. The pipeline")
//! is the one list of vrsm's stages, so every GPU pass must have its row there, every file it names must
//! exist, the README must not grow a second copy, and the relative links of the README and docs/ must lead
//! to files that exist.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn repo_dir() -> PathBuf {
    crate_dir().join("..").join("..")
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// The lines of the table under "## 2. The pipeline" in docs/design.md, up to the next heading.
fn pipeline_table() -> Vec<String> {
    let path = repo_dir().join("docs").join("design.md");
    let text = read(&path);
    let mut lines = text.lines();
    lines
        .by_ref()
        .find(|l| l.trim_end() == "## 2. The pipeline")
        .unwrap_or_else(|| panic!("{} has no heading \"## 2. The pipeline\"", path.display()));
    let table: Vec<String> = lines
        .take_while(|l| !l.starts_with('#'))
        .filter(|l| l.trim_start().starts_with('|'))
        .map(str::to_owned)
        .collect();
    assert!(!table.is_empty(), "{}: no table under \"## 2. The pipeline\"", path.display());
    table
}

/// Every `code span` in the text.
fn code_spans(text: &str) -> Vec<&str> {
    text.split('`').skip(1).step_by(2).collect()
}

/// The GPU pass modules: the `.rs` files under src/gpu/ with a top-level `pub struct …Pass`.
fn gpu_pass_modules() -> BTreeSet<String> {
    let dir = crate_dir().join("src").join("gpu");
    let mut modules = BTreeSet::new();
    for entry in fs::read_dir(&dir).unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display())) {
        let path = entry.expect("directory entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("rs") {
            continue;
        }
        if read(&path).lines().any(defines_a_pass) {
            modules.insert(path.file_stem().and_then(|s| s.to_str()).expect("UTF-8 file name").to_owned());
        }
    }
    modules
}

/// Whether the line is `pub struct NamePass` followed by a space, `{` or `<`.
fn defines_a_pass(line: &str) -> bool {
    let Some(rest) = line.strip_prefix("pub struct ") else { return false };
    let name_len = rest.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(rest.len());
    let (name, after) = rest.split_at(name_len);
    name.ends_with("Pass") && matches!(after.chars().next(), Some(' ' | '{' | '<'))
}

#[test]
fn the_pass_finder_knows_a_pass_when_it_sees_one() {
    assert!(defines_a_pass("pub struct SpokeInscatterPass {"));
    assert!(defines_a_pass("pub struct CameraPass<'a> {"));
    assert!(defines_a_pass("pub struct LightDepthPass {}"));
    assert!(!defines_a_pass("pub struct SpokePasses {"));
    assert!(!defines_a_pass("pub struct SpokeInscatterInputs<'a> {"));
    assert!(!defines_a_pass("    pub struct InnerPass {"));
    assert!(!defines_a_pass("pub struct Pass;"));
}

#[test]
fn every_gpu_pass_is_in_the_design_pipeline_table() {
    let modules = gpu_pass_modules();
    assert!(modules.len() >= 10, "found only these GPU passes under src/gpu/: {modules:?}");
    let table = pipeline_table().join("\n");
    let named: BTreeSet<&str> = code_spans(&table).into_iter().collect();
    let missing: Vec<&String> = modules.iter().filter(|m| !named.contains(m.as_str())).collect();
    assert!(
        missing.is_empty(),
        "docs/design.md, \"2. The pipeline\": no row names the GPU pass module(s) {missing:?} in backticks \
         (give each pass its row, with its module name in the GPU column)"
    );
}

#[test]
fn every_file_the_pipeline_table_names_exists() {
    let src = crate_dir().join("src");
    let mut stale = Vec::new();
    for span in code_spans(&pipeline_table().join("\n")) {
        // `spokes/radial_map.rs::spoke_table` names a file and an item in it.
        let file = span.split("::").next().unwrap_or(span).trim();
        if file.contains(' ') || !(file.ends_with(".rs") || file.ends_with(".wgsl")) {
            continue;
        }
        if !src.join(file).is_file() && !src.join("gpu").join(file).is_file() {
            stale.push(file.to_owned());
        }
    }
    assert!(
        stale.is_empty(),
        "docs/design.md, \"2. The pipeline\" names files that exist neither under crates/vrsm/src/ nor under \
         crates/vrsm/src/gpu/: {stale:?}"
    );
}

#[test]
fn the_readme_has_no_second_pipeline_table() {
    let readme = read(&repo_dir().join("README.md"));
    let copies: Vec<&str> = readme
        .lines()
        .filter(|l| {
            let l = l.trim_start().to_lowercase();
            l.starts_with("| pass") || l.starts_with("| step") || l.starts_with("|pass") || l.starts_with("|step")
        })
        .collect();
    assert!(
        copies.is_empty(),
        "README.md has a pipeline table again ({copies:?}); link to docs/design.md#2-the-pipeline instead"
    );
}

/// The targets of the Markdown links and images in `text` outside code, without their `#anchor`; links
/// with a scheme and links to an anchor of the same page are left out.
fn relative_link_targets(text: &str) -> Vec<String> {
    let mut targets = Vec::new();
    let mut in_fence = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_fence = !in_fence;
            continue;
        }
        if in_fence {
            continue;
        }
        // Drop inline code, whose brackets are not links.
        let prose: String = line.split('`').step_by(2).collect::<Vec<_>>().join(" ");
        let mut rest = prose.as_str();
        while let Some(at) = rest.find("](") {
            rest = &rest[at + 2..];
            let end = rest.find(')').unwrap_or(rest.len());
            let target = rest[..end].split_whitespace().next().unwrap_or("");
            rest = &rest[end..];
            let path = target.split('#').next().unwrap_or("");
            if path.is_empty() || path.contains("://") || path.starts_with("mailto:") {
                continue;
            }
            targets.push(path.to_owned());
        }
    }
    targets
}

#[test]
fn relative_links_in_the_readme_and_docs_lead_to_files_that_exist() {
    let repo = repo_dir();
    let mut pages = vec![repo.join("README.md")];
    let docs = repo.join("docs");
    for entry in fs::read_dir(&docs).unwrap_or_else(|e| panic!("cannot list {}: {e}", docs.display())) {
        let path = entry.expect("directory entry").path();
        if path.extension().and_then(|e| e.to_str()) == Some("md") {
            pages.push(path);
        }
    }
    pages.sort();
    let mut broken = Vec::new();
    for page in &pages {
        let dir = page.parent().expect("a page has a folder");
        for target in relative_link_targets(&read(page)) {
            if !dir.join(&target).exists() {
                let name = page.strip_prefix(&repo).unwrap_or(page).display().to_string();
                broken.push(format!("{name}: {target}"));
            }
        }
    }
    assert!(broken.is_empty(), "links to files that do not exist:\n  {}", broken.join("\n  "));
}

#[test]
fn the_link_finder_skips_code_and_anchors() {
    let text = "See [a](docs/a.md#x), ![b](b.png \"title\") and [c](#here), [d](https://e.org).\n\
                `[not](a link)`\n```\n[x](in/a/fence.md)\n```\n";
    assert_eq!(relative_link_targets(text), vec!["docs/a.md".to_owned(), "b.png".to_owned()]);
}

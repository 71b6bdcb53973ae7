//! The docs stay true: every relative link and anchor in the README and `docs/` resolves, every flag a
//! `gta1 …` command line in them names exists in that command's `--help`, every flag and environment twin of
//! `--help` is documented in `docs/cli.md` (in its command's section or the compute flags), the README stays
//! within 250 lines, and no page reads like a lab notebook.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

const COMMANDS: [&str; 4] = ["ground", "serve", "bench", "models"];

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The Markdown files users read.
fn pages() -> Vec<PathBuf> {
    let mut v = vec![repo().join("README.md"), repo().join("CHANGELOG.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(repo().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    v.extend(docs);
    v.push(repo().join("deploy/kubernetes/crds/README.md"));
    v
}

fn name(p: &Path) -> String {
    p.strip_prefix(repo()).unwrap().display().to_string()
}

/// The text outside fenced code blocks, with inline code spans blanked (links in code are not links).
fn prose(text: &str) -> String {
    let mut out = String::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            out.push('\n');
            continue;
        }
        if fenced {
            out.push('\n');
            continue;
        }
        let mut in_code = false;
        for c in line.chars() {
            if c == '`' {
                in_code = !in_code;
                out.push(' ');
            } else {
                out.push(if in_code { ' ' } else { c });
            }
        }
        out.push('\n');
    }
    out
}

/// GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens; repeats get `-1`, `-2`.
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut out = BTreeSet::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        let Some(h) = line.strip_prefix('#') else {
            continue;
        };
        if fenced {
            continue;
        }
        let h = h.trim_start_matches('#').trim();
        let slug: String = h
            .to_lowercase()
            .chars()
            .filter_map(|c| match c {
                ' ' => Some('-'),
                c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
                _ => None,
            })
            .collect();
        let n = seen.entry(slug.clone()).or_insert(0);
        out.insert(if *n == 0 {
            slug.clone()
        } else {
            format!("{slug}-{n}")
        });
        *n += 1;
    }
    out
}

#[test]
fn links_and_anchors_resolve() {
    let link = regex::Regex::new(r"\]\(([^)\s]+)\)").unwrap();
    let mut broken = Vec::new();
    let mut checked = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for (n, line) in prose(&text).lines().enumerate() {
            for m in link.captures_iter(line) {
                let target = &m[1];
                if target.starts_with("http://")
                    || target.starts_with("https://")
                    || target.starts_with("mailto:")
                {
                    continue;
                }
                checked += 1;
                let (path, anchor) = target.split_once('#').unwrap_or((target, ""));
                let file = if path.is_empty() {
                    page.clone()
                } else {
                    page.parent().unwrap().join(path)
                };
                let at = format!("{}:{}: {target}", name(&page), n + 1);
                if !file.exists() {
                    broken.push(format!("{at}: no such file"));
                    continue;
                }
                if !anchor.is_empty() {
                    let heads = anchors(&std::fs::read_to_string(&file).unwrap_or_default());
                    if !heads.contains(anchor) {
                        broken.push(format!("{at}: no heading with that anchor"));
                    }
                }
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
    assert!(
        checked > 50,
        "only {checked} links found: is the scan working?"
    );
}

/// Each command's long flags and environment twins, from its `--help`.
fn help() -> BTreeMap<&'static str, (BTreeSet<String>, BTreeSet<String>)> {
    let flag = regex::Regex::new(r"(?m)^\s+(?:-[a-zA-Z], )?(--[a-z][a-z0-9-]*)").unwrap();
    let env = regex::Regex::new(r"\[env: ([A-Z0-9_]+)=").unwrap();
    COMMANDS
        .iter()
        .map(|c| {
            let o = Command::new(env!("CARGO_BIN_EXE_gta1"))
                .args([c, "--help"])
                .output()
                .unwrap();
            assert!(o.status.success());
            let text = String::from_utf8(o.stdout).unwrap();
            let flags = flag
                .captures_iter(&text)
                .map(|m| m[1].to_string())
                .filter(|f| f != "--help")
                .collect();
            let envs = env.captures_iter(&text).map(|m| m[1].to_string()).collect();
            (*c, (flags, envs))
        })
        .collect()
}

/// `--flags` named after `gta1 <command>` on a line (continued by a trailing `\`), up to a comment or the end
/// of a code span.
fn command_lines(text: &str) -> Vec<(usize, &'static str, String)> {
    let cmd = regex::Regex::new(r"\bgta1 (ground|serve|bench|models)\b").unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        for m in cmd.captures_iter(line) {
            let which = COMMANDS.iter().find(|c| **c == &m[1]).unwrap();
            let mut rest = line[m.get(0).unwrap().end()..].to_string();
            let mut j = i;
            while rest.trim_end().ends_with('\\') && j + 1 < lines.len() {
                j += 1;
                rest.push(' ');
                rest.push_str(lines[j]);
            }
            let end = rest.find(['`', '#', '|']).unwrap_or(rest.len());
            out.push((i + 1, *which, rest[..end].to_string()));
        }
    }
    out
}

#[test]
fn flags_in_the_docs_exist_and_every_flag_is_documented() {
    let help = help();
    let token = regex::Regex::new(r"(?:^|[\s\[(`])(--[a-z][a-z0-9-]*)").unwrap();
    let mut wrong = Vec::new();
    let mut seen = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for (line, which, rest) in command_lines(&text) {
            for m in token.captures_iter(&rest) {
                seen += 1;
                if !help[which].0.contains(&m[1]) {
                    wrong.push(format!(
                        "{}:{line}: `gta1 {which}` has no {}",
                        name(&page),
                        &m[1]
                    ));
                }
            }
        }
    }
    assert!(seen > 20, "only {seen} flags found on command lines");

    // A flag named on its own in a code span (`--drain-delay`) is one of gta1's, or one of the few other
    // tools' flags the pages name.
    let other_tools = ["--help", "--version", "--features", "--mmproj", "--policy"];
    let span = regex::Regex::new(r"`(--[a-z][a-z0-9-]*)").unwrap();
    let every: BTreeSet<&String> = help.values().flat_map(|(f, _)| f).collect();
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for (n, line) in text.lines().enumerate() {
            for m in span.captures_iter(line) {
                let f = m[1].to_string();
                if !every.contains(&f) && !other_tools.contains(&f.as_str()) {
                    wrong.push(format!(
                        "{}:{}: no gta1 command has {f}",
                        name(&page),
                        n + 1
                    ));
                }
            }
        }
    }

    // docs/cli.md: each command's section (and the shared compute section) documents its flags and twins.
    let cli = std::fs::read_to_string(repo().join("docs/cli.md")).unwrap();
    let mut sections: BTreeMap<String, String> = BTreeMap::new();
    let mut current = String::new();
    for line in cli.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            current = h.trim_matches('`').to_string();
        }
        let s = sections.entry(current.clone()).or_default();
        s.push_str(line);
        s.push('\n');
    }
    let compute = sections
        .get("Compute flags")
        .expect("a Compute flags section")
        .clone();
    let flags_in = |s: &str| -> BTreeSet<String> {
        token.captures_iter(s).map(|m| m[1].to_string()).collect()
    };
    // Flags of other tools that the pages name beside gta1's.
    let others: BTreeSet<String> = ["--features"].iter().map(|s| s.to_string()).collect();
    let compute_flags = flags_in(&compute);
    for f in &compute_flags {
        for c in ["ground", "serve", "bench"] {
            if !help[c].0.contains(f) && !others.contains(f) {
                wrong.push(format!("docs/cli.md, Compute flags: `gta1 {c}` has no {f}"));
            }
        }
    }
    for c in COMMANDS {
        let section = sections
            .get(&format!("gta1 {c}"))
            .unwrap_or_else(|| panic!("docs/cli.md has no section `gta1 {c}`"));
        let documented = flags_in(section);
        for f in &help[c].0 {
            if !documented.contains(f) && !compute_flags.contains(f) {
                wrong.push(format!("docs/cli.md: `gta1 {c} {f}` is not documented"));
            }
        }
        for f in &documented {
            if !help[c].0.contains(f) && !others.contains(f) {
                wrong.push(format!("docs/cli.md, `gta1 {c}`: no such flag {f}"));
            }
        }
        for e in &help[c].1 {
            if !section.contains(e.as_str()) && !compute.contains(e.as_str()) {
                wrong.push(format!(
                    "docs/cli.md: the environment twin {e} of `gta1 {c}` is not documented"
                ));
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn the_readme_is_short_and_no_page_is_a_lab_notebook() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(lines <= 250, "README.md has {lines} lines (at most 250)");
    let notebook = regex::Regex::new(
        r"(?i)\b(this|last|next|earlier|previous|that) session\b|\bsession's\b|this run's hour|\bthe last stop\b",
    )
    .unwrap();
    let mut found = Vec::new();
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for (n, line) in text.lines().enumerate() {
            if let Some(m) = notebook.find(line) {
                found.push(format!("{}:{}: {:?}", name(&page), n + 1, m.as_str()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "docs speak of the project, not of who measured when (date and machine are enough):\n{}",
        found.join("\n")
    );
}

/// Every flag of every command says what it does in `--help` (clap prints an empty line under a flag
/// without a doc comment).
#[test]
fn every_flag_has_help_text() {
    let flag = regex::Regex::new(r"^\s+(?:-[a-zA-Z], )?(--[a-z][a-z0-9-]*)").unwrap();
    let mut bare = Vec::new();
    for c in COMMANDS {
        let o = Command::new(env!("CARGO_BIN_EXE_gta1"))
            .args([c, "--help"])
            .output()
            .unwrap();
        let text = String::from_utf8(o.stdout).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let Some(m) = flag.captures(line) else {
                continue;
            };
            let next = lines.get(i + 1).copied().unwrap_or("");
            // The description is on the flag's line (short help) or the next, indented further.
            let inline = line[m.get(0).unwrap().end()..]
                .split_once("  ")
                .is_some_and(|(_, rest)| !rest.trim().is_empty());
            let below = !next.trim().is_empty() && !flag.is_match(next);
            if !inline && !below {
                bare.push(format!("gta1 {c} {}", &m[1]));
            }
        }
    }
    assert!(bare.is_empty(), "flags without help text: {bare:?}");
}

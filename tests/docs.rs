//! The docs stay true: every relative link and anchor in the README and `docs/` resolves, every flag a
//! `gta1 …` command line in them names exists in that command's `--help`, every flag and environment twin of
//! `--help` is documented in `docs/cli.md` (in its command's section or the compute flags), the README stays
//! within 250 lines, no page reads like a lab notebook, every flag has help text, and every shell block that
//! runs gta1, curl or an example runs as written against the tiny checkpoint (or says why it cannot here).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

const COMMANDS: [&str; 5] = ["ground", "serve", "bench", "models", "mcp"];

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
    let cmd = regex::Regex::new(r"\bgta1 (ground|serve|bench|models|mcp)\b").unwrap();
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
    // deploy/build-image.sh's --cuda, podman's --read-only, the MCP Inspector's --cli.
    let other_tools = [
        "--help",
        "--version",
        "--features",
        "--mmproj",
        "--policy",
        "--cuda",
        "--read-only",
        "--cli",
    ];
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
        for c in ["ground", "serve", "bench", "mcp"] {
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

/// The shell blocks of the README and `docs/` that run gta1, curl or an example: each runs here as written,
/// with only the model (the tiny scripted checkpoint for `HelloKKMe/GTA1-7B`), the ports, the dataset and the
/// screenshot (a 300×170 picture) changed, or is listed in [`CANNOT_RUN`] with the reason. A block that
/// fails, or a new block in neither list, fails the test.
const CANNOT_RUN: [(&str, &str, &str); 7] = [
    (
        "README.md",
        "kubectl create secret",
        "needs a Kubernetes cluster (the manifests are checked by tests/deploy.rs)",
    ),
    (
        "docs/cli.md",
        "gta1 ground --model <dir|hub-id>",
        "a synopsis with placeholders",
    ),
    (
        "docs/cli.md",
        "gta1 serve --model <dir|hub-id>",
        "a synopsis with placeholders",
    ),
    (
        "docs/cli.md",
        "gta1 bench --dataset <file|dir>",
        "a synopsis with placeholders",
    ),
    (
        "docs/cli.md",
        "gta1 mcp --model <dir|hub-id>",
        "a synopsis with placeholders (tests/mcp.rs runs gta1 mcp with MCP clients)",
    ),
    (
        "docs/deploy.md",
        "deploy/build-image.sh -t registry.example.com",
        "needs a registry and a cluster",
    ),
    (
        "docs/deploy.md",
        "for port in 8001 8002 8003",
        "three replicas and Envoy: tests/gateways.rs runs those configs",
    ),
];

/// The fenced `sh` blocks of `page` that run gta1, curl or an example: (first line, text).
fn runnable_blocks(page: &Path) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(page).unwrap();
    let runs =
        regex::Regex::new(r"(?m)^\s*(gta1 |target/release/gta1 |curl |\{ printf|python examples/)")
            .unwrap();
    let mut out = Vec::new();
    let mut block: Option<(String, Vec<&str>)> = None;
    for line in text.lines() {
        if let Some(fence) = line.strip_prefix("```") {
            match block.take() {
                Some((lang, lines)) => {
                    let body = lines.join("\n");
                    if matches!(lang.as_str(), "sh" | "bash" | "shell") && runs.is_match(&body) {
                        out.push((lines[0].trim().to_string(), body));
                    }
                }
                None => block = Some((fence.trim().to_string(), Vec::new())),
            }
        } else if let Some((_, lines)) = &mut block {
            lines.push(line);
        }
    }
    out
}

#[test]
fn the_shell_blocks_of_the_docs_run_as_written() {
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_gta1"));
    let python = std::env::var("GTA1_PYTHON").ok();
    let dir = std::env::temp_dir().join(format!("gta1-doc-blocks-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("bin")).unwrap();
    std::os::unix::fs::symlink(&bin, dir.join("bin/gta1")).unwrap();
    for d in ["tests", "examples", "deploy", "prompts"] {
        std::os::unix::fs::symlink(repo().join(d), dir.join(d)).unwrap();
    }
    // A screenshot the tiny model's context holds (a real 1080p one would not fit its 4,096 tokens), of noise
    // so that it does not compress: its base64 (over 128 KiB) is too long for one command-line argument, as
    // a real screenshot's is, so a block that puts it on the command line fails here.
    let png = {
        let mut state = 12345u32;
        let img = image::RgbImage::from_fn(300, 170, |_, _| {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            let b = (state >> 8).to_le_bytes();
            image::Rgb([b[0], b[1], b[2]])
        });
        let mut v = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut v), image::ImageFormat::Png)
            .unwrap();
        v
    };
    std::fs::write(dir.join("screenshot.png"), png).unwrap();
    std::fs::write(
        dir.join("targets.csv"),
        "image,instruction,x1,y1,x2,y2\nscreenshot.png,Save,0,0,40,40\n",
    )
    .unwrap();
    let free_port = || {
        std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port()
    };
    let tiny = repo().join("tests/fixtures/tiny-scripted");
    let sample = repo().join("tests/data/screenspot-v2-sample");
    let (mut ran, mut listed) = (Vec::new(), BTreeSet::new());
    for page in pages() {
        let page_name = name(&page);
        for (first, body) in runnable_blocks(&page) {
            if let Some((_, _, why)) = CANNOT_RUN
                .iter()
                .find(|(p, start, _)| *p == page_name && first.starts_with(start))
            {
                eprintln!("not run: {page_name}: {first:?}: {why}");
                listed.insert((page_name.clone(), first.clone()));
                continue;
            }
            if body.contains("python examples/") && python.is_none() {
                assert!(
                    std::env::var("GTA1_REQUIRE_PYTHON").is_err(),
                    "GTA1_PYTHON is required but not set"
                );
                eprintln!("skipped (no GTA1_PYTHON): {page_name}: {first:?}");
                continue;
            }
            // The documented port 8000 is this run's server; a block's own `gta1 serve` gets another port.
            let (port, own) = (free_port(), free_port());
            let mut script = String::new();
            for line in body.lines() {
                let t = line.trim_start();
                let line = if t.starts_with("pip install") || t.starts_with("cargo ") {
                    format!("# (not run here) {line}")
                } else if t.starts_with("gta1 serve") || t.starts_with("target/release/gta1 serve")
                {
                    let line = line.split(" #").next().unwrap().replace("--port 8000", "");
                    format!("{line} --port {own} > serve-{own}.log 2>&1 & wait_for {own}")
                } else {
                    line.to_string()
                };
                script.push_str(&line);
                script.push('\n');
            }
            let script = script
                .replace("HelloKKMe/GTA1-7B", tiny.to_str().unwrap())
                .replace("target/release/gta1", "gta1")
                .replace("ScreenSpot-v2/", sample.to_str().unwrap())
                .replace(
                    "ScreenSpot-Pro/",
                    repo().join("tests/fixtures/bench/pro").to_str().unwrap(),
                )
                .replace(
                    "python examples/",
                    &format!("{} examples/", python.clone().unwrap_or_default()),
                )
                .replace("localhost:8000", &format!("127.0.0.1:{port}"))
                .replace("127.0.0.1:8000", &format!("127.0.0.1:{port}"))
                .replace("http://10.0.0.5:8000", &format!("http://127.0.0.1:{port}"))
                .replace("http://gpu-1:8000", &format!("http://127.0.0.1:{port}"))
                .replace("http://gpu-2:8000", &format!("http://127.0.0.1:{port}"));
            let prelude = format!(
                "set -euo pipefail\nexport PATH={bin}:$PATH\n\
                 wait_for() {{ for i in $(seq 300); do curl -fs 127.0.0.1:$1/health >/dev/null && return 0; sleep 0.1; done; cat serve-$1.log; return 1; }}\n\
                 gta1 serve --model {tiny} --profile gta1-7b --port {port} > serve-{port}.log 2>&1 &\nwait_for {port}\n",
                bin = dir.join("bin").display(),
                tiny = tiny.display(),
            );
            let o = Command::new("bash")
                .arg("-c")
                .arg(format!(
                    "{prelude}{script}\nkill $(jobs -p) 2>/dev/null || true"
                ))
                .current_dir(&dir)
                .env_remove("GTA1_API_KEY")
                .env("RUST_LOG", "warn")
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{page_name}: the block starting {first:?} failed:\n{script}\n--- stdout\n{}\n--- stderr\n{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            );
            let stdout = String::from_utf8_lossy(&o.stdout);
            if body.contains("curl") && body.contains("/v1/ground") {
                assert!(
                    stdout.contains("\"results\""),
                    "{page_name}: {first:?}: no grounding answer:\n{stdout}"
                );
            }
            ran.push(format!("{page_name}: {first}"));
        }
    }
    for (p, start, _) in CANNOT_RUN {
        assert!(
            listed
                .iter()
                .any(|(lp, lf)| lp == p && lf.starts_with(start)),
            "CANNOT_RUN lists {p}: {start:?}, which is no longer a block"
        );
    }
    eprintln!("ran {} blocks:\n{}", ran.len(), ran.join("\n"));
    assert!(ran.len() >= 6, "{ran:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

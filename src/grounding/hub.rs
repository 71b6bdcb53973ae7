//! Resolving `--model`: a local checkpoint directory, or a Hugging Face hub id downloaded with `hf-hub` into
//! the standard cache (`HF_HOME`, token from `HF_TOKEN`).

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The model used when none is given.
pub const DEFAULT_MODEL: &str = "HelloKKMe/GTA1-7B";

const REQUIRED: &[&str] = &["config.json"];
/// Fetched when the repository has them: configs, chat templates and every kind of tokenizer file
/// (`tokenizer.json`; `vocab.json` + `merges.txt`; `tiktoken.model` with its `tokenization_*.py`).
const OPTIONAL: &[&str] = &[
    "preprocessor_config.json",
    "generation_config.json",
    "tokenizer_config.json",
    "chat_template.jinja",
    "chat_template.json",
    "tokenizer.json",
    "vocab.json",
    "merges.txt",
    "tiktoken.model",
];

/// Returns a directory holding the checkpoint: `model` itself when it is a directory, else the hub snapshot.
pub fn resolve_model(model: &str, revision: Option<&str>) -> Result<PathBuf> {
    let path = Path::new(model);
    if path.is_dir() {
        return Ok(path.to_path_buf());
    }
    if path.exists()
        || model.starts_with('.')
        || model.starts_with('/')
        || model.split('/').count() != 2
    {
        return Err(Error::Input(format!(
            "--model {model}: not a checkpoint directory and not a hub id of the form owner/name"
        )));
    }
    download(model, revision.unwrap_or("main"))
}

fn download(id: &str, revision: &str) -> Result<PathBuf> {
    use hf_hub::{api::sync::ApiBuilder, Repo, RepoType};
    let offline = |what: &str, e: &dyn std::fmt::Display| {
        Error::Input(format!(
            "cannot download {what} of {id}@{revision} from the Hugging Face hub ({e}). If this machine is \
             offline, download the checkpoint elsewhere and pass its directory: --model /path/to/checkpoint"
        ))
    };
    let mut builder =
        ApiBuilder::from_env().with_progress(std::io::IsTerminal::is_terminal(&std::io::stderr()));
    if let Ok(token) = std::env::var("HF_TOKEN") {
        builder = builder.with_token(Some(token));
    }
    let api = builder.build().map_err(|e| offline("the API client", &e))?;
    let repo = api.repo(Repo::with_revision(
        id.to_string(),
        RepoType::Model,
        revision.to_string(),
    ));
    let mut dir = None;
    for f in REQUIRED {
        let p = repo.get(f).map_err(|e| offline(f, &e))?;
        dir = p.parent().map(Path::to_path_buf);
    }
    for f in OPTIONAL {
        let _ = repo.get(f);
    }
    // The tiktoken tokenizers' split pattern lives in a Python file whose name varies by checkpoint.
    if let Ok(info) = repo.info() {
        for s in info.siblings {
            let name = s.rfilename;
            if name.starts_with("tokenization_") && name.ends_with(".py") {
                let _ = repo.get(&name);
            }
        }
    }
    let dir = dir.expect("config.json has a parent directory");
    match repo.get("model.safetensors.index.json") {
        Ok(index) => {
            let v = crate::model::config::read_json(&index)?;
            let mut shards: Vec<String> = v["weight_map"]
                .as_object()
                .map(|m| {
                    m.values()
                        .filter_map(|s| s.as_str().map(String::from))
                        .collect()
                })
                .unwrap_or_default();
            shards.sort();
            shards.dedup();
            for s in shards {
                repo.get(&s).map_err(|e| offline(&s, &e))?;
            }
        }
        Err(_) => {
            repo.get("model.safetensors")
                .map_err(|e| offline("model.safetensors", &e))?;
        }
    }
    Ok(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_directories_pass_through_and_bad_specs_are_explained() {
        let d = std::env::temp_dir();
        assert_eq!(resolve_model(d.to_str().unwrap(), None).unwrap(), d);
        let e = resolve_model("./no/such/dir", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a checkpoint directory"), "{e}");
        let e = resolve_model("just-a-name", None).unwrap_err().to_string();
        assert!(e.contains("owner/name"), "{e}");
    }

    #[test]
    fn unreachable_hub_says_how_to_pass_a_directory() {
        // Point the client at a closed local port so the test never depends on the network.
        std::env::set_var("HF_ENDPOINT", "http://127.0.0.1:9");
        std::env::set_var("HF_HOME", std::env::temp_dir().join("gta1-hf-test"));
        let e = resolve_model("HelloKKMe/GTA1-7B", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--model /path/to/checkpoint"), "{e}");
    }
}

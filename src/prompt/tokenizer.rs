//! A checkpoint's tokenizer, from whichever files it ships (spec §2.2): `tokenizer.json`; else a GPT-2-style
//! `vocab.json` + `merges.txt`; else a tiktoken BPE (`tiktoken.model`, as OpenCUA and Kimi-VL ship theirs,
//! with the split pattern in the checkpoint's `tokenization_*.py` and the special tokens in
//! `tokenizer_config.json`'s `added_tokens_decoder`). A file that is there but cannot be understood is an error
//! naming the file and what was expected, never a fallback to the next kind.
//!
//! A tiktoken BPE is a byte-level BPE given by ranks alone: it is loaded into `tokenizers`' BPE with the
//! merges the ranks imply (each token's splits into two ranked tokens, in rank order: what transformers'
//! `TikTokenConverter` derives), whole pieces found in the vocabulary taken as they are (`ignore_merges`,
//! tiktoken's first step), the pattern as a `Split` before the byte-level mapping.

use crate::error::{Error, Result};
use std::collections::HashMap;
use std::path::Path;
use tokenizers::models::bpe::{Vocab, BPE};
use tokenizers::pre_tokenizers::byte_level::ByteLevel;
use tokenizers::pre_tokenizers::sequence::Sequence;
use tokenizers::pre_tokenizers::split::{Split, SplitPattern};
use tokenizers::{AddedToken, SplitDelimiterBehavior, Tokenizer};

/// Loads the tokenizer of checkpoint directory `dir`.
pub fn load(dir: &Path) -> Result<Tokenizer> {
    let json = dir.join("tokenizer.json");
    if json.exists() {
        return Tokenizer::from_file(&json)
            .map_err(|e| Error::Prompt(format!("cannot load {}: {e}", json.display())));
    }
    let (vocab, merges) = (dir.join("vocab.json"), dir.join("merges.txt"));
    if vocab.exists() && merges.exists() {
        return from_vocab_and_merges(dir, &vocab, &merges);
    }
    let ranks = dir.join("tiktoken.model");
    if ranks.exists() {
        return from_tiktoken(dir, &ranks);
    }
    Err(Error::Prompt(format!(
        "no tokenizer in {}: looked for tokenizer.json, vocab.json with merges.txt, and tiktoken.model",
        dir.display()
    )))
}

/// GPT-2-style files: byte-level BPE with the Qwen2 split pattern and NFC normalisation (what
/// `Qwen2Tokenizer` applies to them), special tokens from `tokenizer_config.json`.
fn from_vocab_and_merges(dir: &Path, vocab: &Path, merges: &Path) -> Result<Tokenizer> {
    let bpe = BPE::from_file(&vocab.to_string_lossy(), &merges.to_string_lossy())
        .build()
        .map_err(|e| {
            Error::Prompt(format!(
                "cannot load {} with {}: {e}",
                vocab.display(),
                merges.display()
            ))
        })?;
    let mut tokenizer = byte_level(bpe, QWEN2_PATTERN, &vocab.display().to_string())?;
    tokenizer
        .with_normalizer(Some(tokenizers::normalizers::unicode::NFC))
        .map_err(|e| Error::Prompt(format!("cannot set NFC normalisation: {e}")))?;
    add_specials(&mut tokenizer, &added_tokens(dir)?)?;
    Ok(tokenizer)
}

/// The split pattern of `Qwen2Tokenizer` (transformers' `tokenization_qwen2.py`, `PRETOKENIZE_REGEX`).
const QWEN2_PATTERN: &str = r"(?i:'s|'t|'re|'ve|'m|'ll|'d)|[^\r\n\p{L}\p{N}]?\p{L}+|\p{N}| ?[^\s\p{L}\p{N}]+[\r\n]*|\s*[\r\n]+|\s+(?!\S)|\s+";

fn from_tiktoken(dir: &Path, ranks_path: &Path) -> Result<Tokenizer> {
    let ranks = read_ranks(ranks_path)?;
    let (python, pattern) = split_pattern(dir)?;
    let (vocab, merges) = vocab_and_merges(&ranks);
    let specials = added_tokens(dir)?;
    if specials.is_empty() {
        return Err(Error::Prompt(format!(
            "{} has no special tokens: a tiktoken tokenizer needs them in {}'s `added_tokens_decoder`",
            ranks_path.display(),
            dir.join("tokenizer_config.json").display()
        )));
    }
    // The special tokens keep their ids: in the model's vocabulary under their own text.
    let mut vocab = vocab;
    for (id, content, _) in &specials {
        vocab.insert(content.clone(), *id);
    }
    let bpe = BPE::builder()
        .vocab_and_merges(vocab.into_iter().collect::<Vocab>(), merges)
        .ignore_merges(true)
        .build()
        .map_err(|e| {
            Error::Prompt(format!(
                "cannot build the BPE of {}: {e}",
                ranks_path.display()
            ))
        })?;
    let mut tokenizer = byte_level(bpe, &pattern, &python.display().to_string())?;
    add_specials(&mut tokenizer, &specials)?;
    Ok(tokenizer)
}

/// A byte-level BPE tokenizer splitting by `pattern` first (`origin` names where the pattern came from).
fn byte_level(bpe: BPE, pattern: &str, origin: &str) -> Result<Tokenizer> {
    let split = Split::new(
        SplitPattern::Regex(pattern.to_string()),
        SplitDelimiterBehavior::Isolated,
        false,
    )
    .map_err(|e| {
        Error::Prompt(format!(
            "the split pattern of {origin} does not compile: {e}"
        ))
    })?;
    let mut tokenizer = Tokenizer::new(bpe);
    tokenizer.with_pre_tokenizer(Some(Sequence::new(vec![
        split.into(),
        ByteLevel::new(false, true, false).into(),
    ])));
    tokenizer.with_decoder(Some(ByteLevel::default()));
    Ok(tokenizer)
}

fn add_specials(tokenizer: &mut Tokenizer, specials: &[(u32, String, bool)]) -> Result<()> {
    tokenizer
        .add_special_tokens(
            specials
                .iter()
                .map(|(_, content, special)| AddedToken::from(content.clone(), *special)),
        )
        .map_err(|e| Error::Prompt(format!("cannot add the special tokens: {e}")))?;
    Ok(())
}

/// `tiktoken.model`: one `base64(token bytes) rank` per line.
fn read_ranks(path: &Path) -> Result<Vec<(Vec<u8>, u32)>> {
    use base64::Engine;
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |n: usize, why: &str| {
        Error::Prompt(format!(
            "{} line {n}: {why} (a tiktoken BPE file has one `base64-token rank` per line)",
            path.display()
        ))
    };
    let mut ranks = Vec::new();
    for (i, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let mut parts = line.split_whitespace();
        let (Some(token), Some(rank), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err(bad(i + 1, "not two fields"));
        };
        let token = base64::engine::general_purpose::STANDARD
            .decode(token)
            .map_err(|_| bad(i + 1, "the token is not base64"))?;
        let rank: u32 = rank
            .parse()
            .map_err(|_| bad(i + 1, "the rank is not an integer"))?;
        ranks.push((token, rank));
    }
    if ranks.is_empty() {
        return Err(bad(0, "no ranks"));
    }
    Ok(ranks)
}

/// GPT-2's reversible map from bytes to printable characters, which byte-level vocabularies are written in.
fn byte_to_char() -> [char; 256] {
    let mut map = ['\0'; 256];
    let mut extra = 0u32;
    for b in 0..=255u8 {
        let printable = matches!(b, b'!'..=b'~' | 0xA1..=0xAC | 0xAE..=0xFF);
        map[b as usize] = if printable {
            b as char
        } else {
            extra += 1;
            char::from_u32(255 + extra).expect("valid char")
        };
    }
    map
}

type Merges = Vec<(String, String)>;

/// The byte-level vocabulary and the merges tiktoken ranks imply: for each token in rank order, its splits
/// into two tokens that both have ranks, ordered by those ranks.
pub(crate) fn vocab_and_merges(ranks: &[(Vec<u8>, u32)]) -> (HashMap<String, u32>, Merges) {
    let chars = byte_to_char();
    let text = |b: &[u8]| -> String { b.iter().map(|&x| chars[x as usize]).collect() };
    let rank_of: HashMap<&[u8], u32> = ranks.iter().map(|(t, r)| (t.as_slice(), *r)).collect();
    let mut ordered: Vec<&(Vec<u8>, u32)> = ranks.iter().collect();
    ordered.sort_by_key(|(_, r)| *r);
    let mut vocab = HashMap::with_capacity(ranks.len());
    let mut merges = Vec::new();
    for (token, rank) in ordered {
        vocab.insert(text(token), *rank);
        let mut local: Vec<(u32, u32, &[u8], &[u8])> = (1..token.len())
            .filter_map(|i| {
                let (l, r) = token.split_at(i);
                Some((*rank_of.get(l)?, *rank_of.get(r)?, l, r))
            })
            .collect();
        local.sort_by_key(|&(a, b, _, _)| (a, b));
        merges.extend(local.into_iter().map(|(_, _, l, r)| (text(l), text(r))));
    }
    (vocab, merges)
}

/// The split pattern from the checkpoint's `tokenization_*.py`: the `pat_str` assignment, a string literal or
/// `"|".join([...])` of literals (how tiktoken tokenizers write it). Returns the file and the pattern.
fn split_pattern(dir: &Path) -> Result<(std::path::PathBuf, String)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("tokenization_") && n.ends_with(".py"))
        })
        .collect();
    files.sort();
    let Some(py) = files.into_iter().next() else {
        return Err(Error::Prompt(format!(
            "{} has tiktoken.model but no tokenization_*.py: its split pattern (`pat_str`) is written there",
            dir.display()
        )));
    };
    let source = std::fs::read_to_string(&py).map_err(|e| Error::io(&py, e))?;
    let pattern = python_pat_str(&source).ok_or_else(|| {
        Error::Prompt(format!(
            "{}: no readable `pat_str`: expected `pat_str = r\"...\"` or `pat_str = \"|\".join([r\"...\", ...])`",
            py.display()
        ))
    })?;
    Ok((py, pattern))
}

/// The value of the first `pat_str = ...` in Python source.
pub(crate) fn python_pat_str(source: &str) -> Option<String> {
    let at = source.find("pat_str")?;
    let rest = source[at + "pat_str".len()..].trim_start();
    let rest = rest.strip_prefix('=')?.trim_start();
    if let Some((first, after)) = python_string(rest) {
        // A single literal, unless it is the separator of a join.
        let after = after.trim_start();
        let Some(list) = after.strip_prefix(".join(") else {
            return Some(first);
        };
        let mut rest = list.trim_start().strip_prefix('[')?;
        let mut parts = Vec::new();
        loop {
            rest = rest.trim_start();
            if let Some(r) = rest.strip_prefix(']') {
                r.trim_start().strip_prefix(')')?;
                break;
            }
            let (part, after) = python_string(rest)?;
            parts.push(part);
            rest = after.trim_start();
            rest = rest.strip_prefix(',').unwrap_or(rest);
        }
        return (!parts.is_empty()).then(|| parts.join(&first));
    }
    None
}

/// One Python string literal at the start of `s` (prefix `r`/`R` or none; `"`, `'`, `"""`, `'''`), and what
/// follows it. Non-raw literals have their backslash escapes of quotes and backslashes undone.
fn python_string(s: &str) -> Option<(String, &str)> {
    let (raw, s) = match s.as_bytes().first()? {
        b'r' | b'R' => (true, &s[1..]),
        _ => (false, s),
    };
    let quote = ["\"\"\"", "'''", "\"", "'"]
        .into_iter()
        .find(|q| s.starts_with(q))?;
    let body = &s[quote.len()..];
    let mut i = 0;
    let bytes = body.as_bytes();
    while i < bytes.len() {
        if bytes[i] == b'\\' {
            i += 2;
            continue;
        }
        if body[i..].starts_with(quote) {
            let text = &body[..i];
            let value = if raw {
                text.to_string()
            } else {
                text.replace("\\\\", "\u{0}")
                    .replace("\\\"", "\"")
                    .replace("\\'", "'")
                    .replace('\u{0}', "\\")
            };
            return Some((value, &body[i + quote.len()..]));
        }
        i += 1;
    }
    None
}

/// `(id, content, special)` of each token in `tokenizer_config.json`'s `added_tokens_decoder` (empty when the
/// file or the field is absent), by id.
fn added_tokens(dir: &Path) -> Result<Vec<(u32, String, bool)>> {
    let path = dir.join("tokenizer_config.json");
    if !path.exists() {
        return Ok(vec![]);
    }
    let v = crate::model::config::read_json(&path)?;
    let Some(map) = v.get("added_tokens_decoder").and_then(|m| m.as_object()) else {
        return Ok(vec![]);
    };
    let mut out = Vec::with_capacity(map.len());
    for (id, t) in map {
        let bad = || {
            Error::Prompt(format!(
                "{}: `added_tokens_decoder` entry {id} must map an integer id to {{\"content\": ..., \"special\": ...}}",
                path.display()
            ))
        };
        let id: u32 = id.parse().map_err(|_| bad())?;
        let content = t.get("content").and_then(|c| c.as_str()).ok_or_else(bad)?;
        let special = t.get("special").and_then(|s| s.as_bool()).unwrap_or(true);
        out.push((id, content.to_string(), special));
    }
    out.sort_by_key(|(id, _, _)| *id);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `vocab.json` + `merges.txt` (as GPT-2-style checkpoints ship them) tokenise as the `tokenizer.json` they
    /// were written from: the real Qwen2.5-VL tokenizer, split into the two files (and its special tokens into
    /// `added_tokens_decoder`) here.
    #[test]
    fn vocab_and_merges_files_give_the_tokenizer_json_ids() {
        let real = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/qwen2.5-vl-tokenizer");
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(real.join("tokenizer.json")).unwrap())
                .unwrap();
        let dir = std::env::temp_dir().join(format!("gta1-vocab-merges-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("vocab.json"), json["model"]["vocab"].to_string()).unwrap();
        let mut merges = String::from("#version: 0.2\n");
        for m in json["model"]["merges"].as_array().unwrap() {
            merges.push_str(&format!(
                "{} {}\n",
                m[0].as_str().unwrap(),
                m[1].as_str().unwrap()
            ));
        }
        std::fs::write(dir.join("merges.txt"), merges).unwrap();
        // The special tokens as transformers writes them beside such files.
        let added: serde_json::Map<String, serde_json::Value> = json["added_tokens"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| {
                (
                    t["id"].to_string(),
                    serde_json::json!({"content": t["content"], "special": t["special"]}),
                )
            })
            .collect();
        std::fs::write(
            dir.join("tokenizer_config.json"),
            serde_json::json!({"added_tokens_decoder": added}).to_string(),
        )
        .unwrap();
        let want = load(&real).unwrap();
        let got = load(&dir).unwrap();
        for text in [
            "click the blue Save button",
            "<|im_start|>system\nYou are a helpful assistant.<|im_end|>\n<|vision_start|><|image_pad|><|vision_end|>",
            "Numbers 1234567, CamelCase they'll  spaces\n\n\ttabs",
            "中文：点击保存。 emoji 👍🏽 «quotes» — e\u{301}cole (NFC)",
        ] {
            let (a, b) = (want.encode(text, false).unwrap(), got.encode(text, false).unwrap());
            assert_eq!(a.get_ids(), b.get_ids(), "{text:?}");
            assert_eq!(got.decode(b.get_ids(), false).unwrap(), want.decode(a.get_ids(), false).unwrap());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn pat_str_is_read_as_python_writes_it() {
        let joined = r#"
class TikTokenV3:
    pat_str = "|".join(
        [
            r"""[\p{Han}]+""",
            r"""\p{N}{1,3}""",
            r'''\s+(?!\S)''',
        ]
    )
"#;
        assert_eq!(
            python_pat_str(joined).unwrap(),
            r"[\p{Han}]+|\p{N}{1,3}|\s+(?!\S)"
        );
        let single = "PAT = 1\n        self.pat_str = r\"\\p{L}+| ?\\p{N}\"\n";
        assert_eq!(python_pat_str(single).unwrap(), r"\p{L}+| ?\p{N}");
        let escaped = "pat_str = \"a\\\\s|\\\"q\\\"\"";
        assert_eq!(python_pat_str(escaped).unwrap(), r#"a\s|"q""#);
        for bad in [
            "no pattern here",
            "pat_str = compute()",
            "pat_str = \"|\".join([r\"a\"",
        ] {
            assert!(python_pat_str(bad).is_none(), "{bad}");
        }
    }

    #[test]
    fn ranks_give_byte_level_merges_in_rank_order() {
        let ranks: Vec<(Vec<u8>, u32)> = [
            (&b"a"[..], 0),
            (b"b", 1),
            (b" ", 2),
            (b"ab", 3),
            (b" a", 4),
            (b"aba", 5),
            (b" ab", 6),
        ]
        .iter()
        .map(|(t, r)| (t.to_vec(), *r))
        .collect();
        let (vocab, merges) = vocab_and_merges(&ranks);
        assert_eq!(vocab["Ġ"], 2, "the space is written as GPT-2 writes it");
        assert_eq!(vocab["Ġab"], 6);
        let m: Vec<(&str, &str)> = merges
            .iter()
            .map(|(a, b)| (a.as_str(), b.as_str()))
            .collect();
        // " ab" splits as (" ", "ab") and (" a", "b"): ordered by the ranks of the parts.
        assert_eq!(
            m,
            [
                ("a", "b"),
                ("Ġ", "a"),
                ("ab", "a"),
                ("Ġ", "ab"),
                ("Ġa", "b")
            ]
        );
        assert_eq!(byte_to_char()[0], 'Ā');
        assert_eq!(byte_to_char()[b'!' as usize], '!');
    }
}

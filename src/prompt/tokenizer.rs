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
use crate::model::files::{self, Kind};
use std::collections::HashMap;
use std::path::Path;
use tokenizers::models::bpe::{Vocab, BPE};
use tokenizers::pre_tokenizers::byte_level::ByteLevel;
use tokenizers::pre_tokenizers::sequence::Sequence;
use tokenizers::pre_tokenizers::split::{Split, SplitPattern};
use tokenizers::{AddedToken, SplitDelimiterBehavior, Tokenizer};

/// Loads the tokenizer of checkpoint directory `dir`. Its truncation and padding are turned off: a chat
/// prompt is never cut or padded (transformers' `apply_chat_template` passes neither), whatever
/// `tokenizer.json` says.
pub fn load(dir: &Path) -> Result<Tokenizer> {
    let mut tokenizer = load_files(dir)?;
    tokenizer
        .with_truncation(None)
        .map_err(|e| Error::Prompt(format!("cannot turn truncation off: {e}")))?;
    tokenizer.with_padding(None);
    Ok(tokenizer)
}

fn load_files(dir: &Path) -> Result<Tokenizer> {
    let json = dir.join("tokenizer.json");
    if files::present(&json) {
        let bytes = files::read(&json, Kind::Tokenizer)?;
        return Tokenizer::from_bytes(&bytes)
            .map_err(|e| Error::Prompt(format!("cannot load {}: {e}", json.display())));
    }
    let (vocab, merges) = (dir.join("vocab.json"), dir.join("merges.txt"));
    if files::present(&vocab) && files::present(&merges) {
        return from_vocab_and_merges(dir, &vocab, &merges);
    }
    let ranks = dir.join("tiktoken.model");
    if files::present(&ranks) {
        return from_tiktoken(dir, &ranks);
    }
    Err(Error::Prompt(format!(
        "no tokenizer in {}: looked for tokenizer.json, vocab.json with merges.txt, and tiktoken.model",
        dir.display()
    )))
}

/// GPT-2-style files: byte-level BPE with the Qwen2 split pattern and NFC normalisation (what
/// `Qwen2Tokenizer` applies to them), special tokens from `tokenizer_config.json` at the ids it gives them
/// (transformers keeps those ids; appended, they would shift).
fn from_vocab_and_merges(dir: &Path, vocab_path: &Path, merges_path: &Path) -> Result<Tokenizer> {
    let bad = |path: &Path, why: String| Error::Prompt(format!("{}: {why}", path.display()));
    let vocab: HashMap<String, u32> = serde_json::from_slice(&files::read(vocab_path, Kind::Json)?)
        .map_err(|e| {
            bad(
                vocab_path,
                format!("expected a JSON object of token → id (below 2^32): {e}"),
            )
        })?;
    let text = files::read_text(merges_path, Kind::Tokenizer)?;
    let mut merges = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.starts_with("#version") || line.is_empty() {
            continue;
        }
        let mut parts = line.split(' ');
        let (Some(a), Some(b), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err(bad(
                merges_path,
                format!("line {}: expected two tokens separated by one space", i + 1),
            ));
        };
        merges.push((a.to_string(), b.to_string()));
    }
    let specials = added_tokens(dir)?;
    let vocab = with_specials(vocab, &specials, vocab_path)?;
    let bpe = BPE::builder()
        .vocab_and_merges(vocab.into_iter().collect::<Vocab>(), merges)
        .build()
        .map_err(|e| {
            Error::Prompt(format!(
                "cannot load {} with {}: {e}",
                vocab_path.display(),
                merges_path.display()
            ))
        })?;
    let mut tokenizer = byte_level(bpe, QWEN2_PATTERN, &vocab_path.display().to_string())?;
    tokenizer
        .with_normalizer(Some(tokenizers::normalizers::unicode::NFC))
        .map_err(|e| Error::Prompt(format!("cannot set NFC normalisation: {e}")))?;
    add_specials(&mut tokenizer, &specials)?;
    Ok(tokenizer)
}

/// The vocabulary with each special token at its own id; an id or a text the vocabulary already gives to
/// something else is an error (the ids would otherwise depend on insertion order).
fn with_specials(
    mut vocab: HashMap<String, u32>,
    specials: &[(u32, String, bool)],
    origin: &Path,
) -> Result<HashMap<String, u32>> {
    let by_id: HashMap<u32, &str> = vocab.iter().map(|(t, &i)| (i, t.as_str())).collect();
    let clash = |content: &str, id: u32, what: String| {
        Error::Prompt(format!(
            "tokenizer_config.json gives the special token {content:?} id {id}, but {} already uses {what}",
            origin.display()
        ))
    };
    let mut seen: HashMap<&str, u32> = HashMap::new();
    for (id, content, _) in specials {
        if let Some(first) = seen.insert(content, *id) {
            return Err(Error::Prompt(format!(
                "tokenizer_config.json gives the special token {content:?} two ids, {first} and {id}; each \
                 special token needs one (for {})",
                origin.display()
            )));
        }
        match (vocab.get(content), by_id.get(id)) {
            (Some(&have), _) if have != *id => {
                return Err(clash(content, *id, format!("id {have} for it")))
            }
            (None, Some(other)) => {
                return Err(clash(content, *id, format!("id {id} for {other:?}")))
            }
            _ => {}
        }
    }
    for (id, content, _) in specials {
        vocab.insert(content.clone(), *id);
    }
    Ok(vocab)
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
    let vocab = with_specials(vocab, &specials, ranks_path)?;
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
    let text = files::read_text(path, Kind::Tokenizer)?;
    let bad = |n: usize, why: &str| {
        Error::Prompt(format!(
            "{} line {n}: {why} (a tiktoken BPE file has one `base64-token rank` per line)",
            path.display()
        ))
    };
    let mut ranks = Vec::new();
    // A rank or a token given twice would leave the ids to the order of insertion.
    let (mut by_rank, mut by_token) = (HashMap::new(), HashMap::new());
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
        if let Some(line) = by_rank.insert(rank, i + 1) {
            return Err(bad(
                i + 1,
                &format!("rank {rank} is given on line {line} too"),
            ));
        }
        if let Some(line) = by_token.insert(token.clone(), i + 1) {
            return Err(bad(
                i + 1,
                &format!("the token is given on line {line} too"),
            ));
        }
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
///
/// Linear in the file: the ranked prefixes of a token are found by walking a trie of the tokens, its ranked
/// suffixes by walking a trie of the reversed tokens (looking each split up in a hash map would hash every
/// prefix: quadratic in a token's length, 51 s for one 600 KB token).
pub(crate) fn vocab_and_merges(ranks: &[(Vec<u8>, u32)]) -> (HashMap<String, u32>, Merges) {
    let chars = byte_to_char();
    let text = |b: &[u8]| -> String { b.iter().map(|&x| chars[x as usize]).collect() };
    let mut forward = Trie::default();
    let mut backward = Trie::default();
    for (token, rank) in ranks {
        forward.insert(token.iter().copied(), *rank);
        backward.insert(token.iter().rev().copied(), *rank);
    }
    let mut ordered: Vec<&(Vec<u8>, u32)> = ranks.iter().collect();
    ordered.sort_by_key(|(_, r)| *r);
    let mut vocab = HashMap::with_capacity(ranks.len());
    let mut merges = Vec::new();
    for (token, rank) in ordered {
        vocab.insert(text(token), *rank);
        let n = token.len();
        // prefix[i] = rank of token[..i]; suffix[i] = rank of token[i..].
        let mut prefix = vec![None; n + 1];
        for (len, r) in forward.walk(token.iter().copied()) {
            prefix[len] = Some(r);
        }
        let mut suffix = vec![None; n + 1];
        for (len, r) in backward.walk(token.iter().rev().copied()) {
            suffix[n - len] = Some(r);
        }
        let mut local: Vec<(u32, u32, usize)> = (1..n)
            .filter_map(|i| Some((prefix[i]?, suffix[i]?, i)))
            .collect();
        local.sort_by_key(|&(a, b, _)| (a, b));
        merges.extend(
            local
                .into_iter()
                .map(|(_, _, i)| (text(&token[..i]), text(&token[i..]))),
        );
    }
    (vocab, merges)
}

/// A byte trie with the rank of each node that ends a token.
#[derive(Default)]
struct Trie {
    /// (node, byte) → child node; node 0 is the root.
    next: HashMap<(u32, u8), u32>,
    rank: Vec<Option<u32>>,
}

impl Trie {
    fn insert(&mut self, bytes: impl Iterator<Item = u8>, rank: u32) {
        if self.rank.is_empty() {
            self.rank.push(None);
        }
        let mut node = 0u32;
        for b in bytes {
            let fresh = self.rank.len() as u32;
            node = *self.next.entry((node, b)).or_insert(fresh);
            if node == fresh {
                self.rank.push(None);
            }
        }
        // The first rank wins, as the hash map of ranks kept it.
        self.rank[node as usize].get_or_insert(rank);
    }

    /// `(length, rank)` of each ranked prefix of `bytes`, shortest first.
    fn walk(&self, bytes: impl Iterator<Item = u8>) -> Vec<(usize, u32)> {
        let mut out = Vec::new();
        let mut node = 0u32;
        for (i, b) in bytes.enumerate() {
            let Some(&child) = self.next.get(&(node, b)) else {
                break;
            };
            node = child;
            if let Some(r) = self.rank[node as usize] {
                out.push((i + 1, r));
            }
        }
        out
    }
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
    let source = files::read_text(&py, Kind::Source)?;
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
    // Byte offsets only ever stop at ASCII bytes (quotes, backslashes, `r`), which are char boundaries in
    // UTF-8, so the slices below are safe for any text in the literal.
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
        if bytes[i..].starts_with(quote.as_bytes()) {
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
    if !files::present(&path) {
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

/// Longest replacement a tokenizer rule may write for one match, whatever the pattern's length.
const MAX_SMALL_REPLACEMENT: usize = 16;
/// How many times its pattern a longer replacement may be.
const MAX_REPLACEMENT_FACTOR: usize = 4;
/// Bound on the product of every rule's expansion (rules in sequence multiply).
const MAX_TOTAL_EXPANSION: usize = 1024;

/// Refuses a tokenizer whose normalizer or decoder rules expand text beyond a small factor
/// (`Replace "Z" → 200,000 × "y"` turned a 30,000-character instruction into 6 GB): each `Replace` may write
/// at most [`MAX_SMALL_REPLACEMENT`] bytes, or [`MAX_REPLACEMENT_FACTOR`] times its literal pattern (a regex
/// pattern counts as one byte), each `Prepend` at most [`MAX_SMALL_REPLACEMENT`] bytes, and all of them
/// together at most [`MAX_TOTAL_EXPANSION`] times. The released tokenizers' rules write one to three bytes
/// per match. Unicode normalization expands within fixed bounds and is not counted. The per-request bound
/// on what tokenising may allocate is the sandbox's ([`super::bounded`]).
pub fn check_expansion(tokenizer: &Tokenizer) -> Result<()> {
    let rules = [
        (
            "normalizer",
            tokenizer.get_normalizer().map(serde_json::to_value),
        ),
        ("decoder", tokenizer.get_decoder().map(serde_json::to_value)),
    ];
    let mut total = 1usize;
    for (part, value) in rules {
        let Some(value) = value.transpose().ok().flatten() else {
            continue;
        };
        let mut found = Vec::new();
        expanding_rules(&value, &mut found);
        for (rule, pattern_len, content_len) in found {
            let factor = content_len.div_ceil(pattern_len.max(1)).max(1);
            if content_len > MAX_SMALL_REPLACEMENT
                && content_len > MAX_REPLACEMENT_FACTOR * pattern_len.max(1)
            {
                return Err(Error::Checkpoint(format!(
                    "the checkpoint's tokenizer is refused: its {part} rule {rule} writes {content_len} bytes \
                     per match of a {pattern_len}-byte pattern, which multiplies text {factor} times (at most \
                     {MAX_SMALL_REPLACEMENT} bytes or {MAX_REPLACEMENT_FACTOR}x the pattern are accepted)"
                )));
            }
            total = total.saturating_mul(factor);
            if total > MAX_TOTAL_EXPANSION {
                return Err(Error::Checkpoint(format!(
                    "the checkpoint's tokenizer is refused: its rules together multiply text more than \
                     {MAX_TOTAL_EXPANSION} times (the last counted: {part} {rule})"
                )));
            }
        }
    }
    Ok(())
}

/// `(rule, pattern bytes, replacement bytes)` of every `Replace` and `Prepend` in a serialized normalizer or
/// decoder (sequences nest).
fn expanding_rules(v: &serde_json::Value, out: &mut Vec<(String, usize, usize)>) {
    match v {
        serde_json::Value::Array(items) => items.iter().for_each(|i| expanding_rules(i, out)),
        serde_json::Value::Object(map) => {
            let text = |k: &str| map.get(k).and_then(|c| c.as_str());
            match map.get("type").and_then(|t| t.as_str()) {
                Some("Replace") => {
                    let content = text("content").unwrap_or("");
                    let (shown, len) = match map.get("pattern") {
                        Some(serde_json::Value::Object(p)) => {
                            match p.get("String").and_then(|s| s.as_str()) {
                                Some(s) => (
                                    format!("{:?}", s.chars().take(20).collect::<String>()),
                                    s.len(),
                                ),
                                None => ("a regex".to_string(), 1),
                            }
                        }
                        _ => ("?".to_string(), 1),
                    };
                    out.push((format!("Replace {shown}"), len, content.len()));
                }
                Some("Prepend") => {
                    let p = text("prepend").unwrap_or("");
                    if p.len() > MAX_SMALL_REPLACEMENT {
                        out.push(("Prepend".to_string(), 0, p.len()));
                    }
                }
                _ => {}
            }
            map.values().for_each(|i| expanding_rules(i, out));
        }
        _ => {}
    }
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
        let dir = crate::test_util::ScratchDir::new("gta1-vocab-merges", "real");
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

    /// A 600 KB token once took 51 s to load (every prefix hashed); the tries make it linear.
    #[test]
    fn tiktoken_loading_is_linear_in_a_tokens_length() {
        let mut ranks: Vec<(Vec<u8>, u32)> = (0..=255u8).map(|b| (vec![b], b as u32)).collect();
        ranks.push((b"aa".to_vec(), 256));
        ranks.push((vec![b'a'; 600_000], 257));
        let t = std::time::Instant::now();
        let (vocab, merges) = vocab_and_merges(&ranks);
        assert!(t.elapsed().as_secs_f64() < 5.0, "{:?}", t.elapsed());
        assert_eq!(vocab.len(), 258);
        // "aa" = a + a; the long token has no split into two tokens, so no merge.
        assert!(merges.contains(&("a".to_string(), "a".to_string())));
    }

    #[test]
    fn non_ascii_text_in_pat_str_never_cuts_a_character() {
        for src in [
            "pat_str = \"\\é|ü\"",
            "pat_str = r\"日本|\\p{L}\"",
            "pat_str = \"\\\u{e9}",
            "pat_str = \"é",
        ] {
            // Parses or declines; never panics.
            let _ = python_pat_str(src);
        }
        assert_eq!(python_pat_str("pat_str = r\"日本|x\"").unwrap(), "日本|x");
    }

    /// A tiktoken tokenizer whose special tokens or ranks contradict each other is refused with what clashes
    /// (the ids would otherwise depend on the order of insertion); the consistent one loads.
    #[test]
    fn tiktoken_specials_and_ranks_that_clash_are_refused() {
        use base64::Engine;
        let b64 = |t: &[u8]| base64::engine::general_purpose::STANDARD.encode(t);
        let dir = scratch("tiktoken-clash");
        std::fs::write(
            dir.join("tokenization_test.py"),
            "pat_str = r\"\\S+|\\s+\"\n",
        )
        .unwrap();
        let mut ranks: String = (0..=255u8)
            .map(|b| format!("{} {b}\n", b64(&[b])))
            .collect();
        ranks.push_str(&format!("{} 256\n", b64(b"ab")));
        std::fs::write(dir.join("tiktoken.model"), &ranks).unwrap();
        let config = |added: &str| {
            std::fs::write(
                dir.join("tokenizer_config.json"),
                format!(r#"{{"added_tokens_decoder": {{{added}}}}}"#),
            )
            .unwrap()
        };
        config(r#""300": {"content": "<|im_end|>", "special": true}"#);
        let t = load(&dir).unwrap();
        assert_eq!(t.token_to_id("<|im_end|>"), Some(300));
        assert_eq!(
            t.encode("ab<|im_end|>", false).unwrap().get_ids(),
            [256, 300]
        );
        // A special token at an id the ranks give to "ab".
        config(r#""256": {"content": "<|im_end|>", "special": true}"#);
        let e = load(&dir).unwrap_err().to_string();
        assert!(
            e.contains("id 256 for") && e.contains("tiktoken.model"),
            "{e}"
        );
        // One special token under two ids.
        config(
            r#""300": {"content": "<|im_end|>", "special": true},
               "301": {"content": "<|im_end|>", "special": true}"#,
        );
        let e = load(&dir).unwrap_err().to_string();
        assert!(e.contains("two ids"), "{e}");
        // A rank given twice, and a token given twice.
        config(r#""300": {"content": "<|im_end|>", "special": true}"#);
        std::fs::write(
            dir.join("tiktoken.model"),
            format!("{ranks}{} 256\n", b64(b"ba")),
        )
        .unwrap();
        let e = load(&dir).unwrap_err().to_string();
        assert!(
            e.contains("line 258") && e.contains("rank 256 is given on line 257"),
            "{e}"
        );
        std::fs::write(
            dir.join("tiktoken.model"),
            format!("{ranks}{} 257\n", b64(b"ab")),
        )
        .unwrap();
        let e = load(&dir).unwrap_err().to_string();
        assert!(
            e.contains("line 258") && e.contains("token is given on line 257"),
            "{e}"
        );
    }

    fn scratch(tag: &str) -> crate::test_util::ScratchDir {
        crate::test_util::ScratchDir::new("gta1-tok", tag)
    }

    /// transformers' apply_chat_template neither truncates nor pads: whatever tokenizer.json says.
    #[test]
    fn truncation_and_padding_of_tokenizer_json_are_ignored() {
        let real =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny-tokenizer");
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(real.join("tokenizer.json")).unwrap())
                .unwrap();
        v["truncation"] = serde_json::json!({"direction": "Left", "max_length": 20, "strategy": "LongestFirst", "stride": 0});
        v["padding"] = serde_json::json!({"strategy": {"Fixed": 3000}, "direction": "Right", "pad_to_multiple_of": null,
                                          "pad_id": 0, "pad_type_id": 0, "pad_token": "!"});
        let dir = scratch("trunc");
        std::fs::write(dir.join("tokenizer.json"), v.to_string()).unwrap();
        let text = "<|im_start|>system\nYou are a helpful assistant.<|im_end|>\n<|im_start|>user\nclick the blue Save button and then the next one<|im_end|>";
        let want = load(&real).unwrap().encode(text, false).unwrap();
        let got = load(&dir).unwrap().encode(text, false).unwrap();
        assert!(want.get_ids().len() > 20);
        assert_eq!(got.get_ids(), want.get_ids());
    }

    /// vocab.json + merges.txt: the special tokens keep tokenizer_config.json's ids (appended, they shift),
    /// and an id the vocabulary gives to another token is an error.
    #[test]
    fn special_tokens_of_vocab_and_merges_keep_their_ids() {
        let dir = scratch("specials");
        std::fs::write(dir.join("vocab.json"), r#"{"a": 0, "b": 1, "ab": 2}"#).unwrap();
        std::fs::write(dir.join("merges.txt"), "#version: 0.2\na b\n").unwrap();
        std::fs::write(
            dir.join("tokenizer_config.json"),
            r#"{"added_tokens_decoder": {"10": {"content": "<|im_end|>", "special": true},
                                          "7": {"content": "<|im_start|>", "special": true}}}"#,
        )
        .unwrap();
        let t = load(&dir).unwrap();
        assert_eq!(t.token_to_id("<|im_start|>"), Some(7));
        assert_eq!(t.token_to_id("<|im_end|>"), Some(10));
        assert_eq!(
            t.encode("<|im_start|>ab<|im_end|>", false)
                .unwrap()
                .get_ids(),
            [7, 2, 10]
        );
        std::fs::write(
            dir.join("tokenizer_config.json"),
            r#"{"added_tokens_decoder": {"1": {"content": "<|im_end|>", "special": true}}}"#,
        )
        .unwrap();
        let e = load(&dir).unwrap_err().to_string();
        assert!(e.contains("id 1 for \"b\""), "{e}");
    }
    #[test]
    fn rules_that_multiply_text_are_refused_and_the_released_ones_pass() {
        use tokenizers::normalizers::{replace::Replace, Prepend, Sequence};
        let base = || {
            Tokenizer::from_file(
                std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("tests/data/qwen2.5-vl-tokenizer/tokenizer.json"),
            )
            .unwrap()
        };
        check_expansion(&base()).unwrap();
        let with = |n: tokenizers::NormalizerWrapper| {
            let mut t = base();
            t.with_normalizer(Some(n)).unwrap();
            check_expansion(&t)
        };
        let bomb = Replace::new("Z", "y".repeat(200_000)).unwrap();
        let e = with(bomb.into()).unwrap_err().to_string();
        assert!(
            e.contains("Replace \"Z\"") && e.contains("200000 bytes"),
            "{e}"
        );
        // Llama's and Metaspace-style rules pass.
        with(Replace::new(" ", "\u{2581}").unwrap().into()).unwrap();
        with(Prepend::new("\u{2581}".into()).into()).unwrap();
        // Small rules in sequence multiply.
        let chain: Vec<tokenizers::NormalizerWrapper> = (0..8)
            .map(|_| Replace::new("a", "aaaa").unwrap().into())
            .collect();
        let e = with(Sequence::new(chain).into()).unwrap_err().to_string();
        assert!(e.contains("together"), "{e}");
        let e = with(Prepend::new("x".repeat(1000)).into())
            .unwrap_err()
            .to_string();
        assert!(e.contains("Prepend"), "{e}");
    }
}

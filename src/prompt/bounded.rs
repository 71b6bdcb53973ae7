//! Keeping a checkpoint's chat template and tokenizer within bounded time and memory.
//!
//! The template is code from the checkpoint, and its tokenizer's normalizers and pre-tokenizers are rules
//! from it. The bounds:
//! - **compile**: a tag may hold at most [`MAX_TAG_TOKENS`] tokens, and the template compiles on a thread
//!   with a [`COMPILE_STACK`] stack: minijinja's parser builds `1 ~ 1 ~ …`, `.a.a…` and `|f|f…` chains as
//!   deep trees that its code generator walks recursively, so a long chain overflowed the main thread's stack;
//! - **time**: minijinja's fuel, [`TEMPLATE_FUEL`] instructions per render (a render of the released
//!   templates takes a few hundred), so nested `range(100000)` loops, or a loop over the user's text, stop
//!   with an error instead of holding the worker;
//! - **output**: [`CappedOutput`] stops a render that writes more than [`output_cap`];
//! - **rules**: tokenizer rules that expand text are checked when loaded ([`super::tokenizer`]);
//! - **memory**, per request: minijinja has no bound for what a render allocates (a string doubled 40 times
//!   never reaches the output), so on Linux every render and tokenisation runs in a
//!   [`Sandbox`](super::sandbox::Sandbox), a child process under an address-space limit (see there).
//!   Elsewhere the bounds above apply, not this one.

use super::{ContentPart, Message};
use crate::error::{Error, Result};

/// Template instructions per render.
pub const TEMPLATE_FUEL: u64 = 2_000_000;

/// Largest rendered prompt for `messages`: 1 MiB of markup plus four times their text (templates add a few
/// hundred bytes per message; none repeats the text more than once).
pub fn output_cap(messages: &[Message]) -> usize {
    (1 << 20) + text_bytes(messages).saturating_mul(4)
}

/// Bytes of text in `messages` (an image part counts 64).
pub fn text_bytes(messages: &[Message]) -> usize {
    messages
        .iter()
        .map(|m| match &m.content {
            super::Content::Text(t) => t.len(),
            super::Content::Parts(p) => p
                .iter()
                .map(|p| match p {
                    ContentPart::Text { text } => text.len(),
                    ContentPart::Image => 64,
                })
                .sum(),
        })
        .sum()
}

/// An output that refuses to grow past its cap.
pub struct CappedOutput {
    buf: Vec<u8>,
    cap: usize,
    overflowed: bool,
}

impl CappedOutput {
    pub fn new(cap: usize) -> Self {
        Self {
            buf: Vec::new(),
            cap,
            overflowed: false,
        }
    }
    pub fn overflowed(&self) -> bool {
        self.overflowed
    }
    pub fn into_string(self) -> std::result::Result<String, std::string::FromUtf8Error> {
        String::from_utf8(self.buf)
    }
}

impl std::io::Write for CappedOutput {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        if self.buf.len() + b.len() > self.cap {
            self.overflowed = true;
            return Err(std::io::Error::other("chat template output over its cap"));
        }
        self.buf.extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Tokens one template tag (`{{ … }}`, `{% … %}`) may hold; the released templates' longest has a few
/// dozen. Bounds the depth of the trees minijinja compiles recursively.
pub const MAX_TAG_TOKENS: usize = 4_000;

/// Stack of the thread that compiles a template: ample for [`MAX_TAG_TOKENS`]-deep trees (measured by the
/// test `chains_at_the_tag_limit_compile`), reserved lazily, so it costs what it uses.
pub const COMPILE_STACK: usize = 256 << 20;

/// Counts the tokens of each tag of `source` (string literals count as one) and refuses a tag with more
/// than [`MAX_TAG_TOKENS`], naming its line.
pub fn check_template_shape(source: &str) -> Result<()> {
    let b = source.as_bytes();
    let mut i = 0;
    while i + 1 < b.len() {
        let close: &[u8] = match &b[i..i + 2] {
            b"{{" => b"}}",
            b"{%" => b"%}",
            b"{#" => {
                // A comment: skip to its end.
                i = source[i + 2..]
                    .find("#}")
                    .map_or(b.len(), |e| i + 2 + e + 2);
                continue;
            }
            _ => {
                i += 1;
                continue;
            }
        };
        let start = i;
        i += 2;
        let mut tokens = 0usize;
        let mut in_word = false;
        while i < b.len() && !b[i..].starts_with(close) {
            let c = b[i];
            if c == b'"' || c == b'\'' {
                tokens += 1;
                in_word = false;
                i += 1;
                while i < b.len() && b[i] != c {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
                continue;
            }
            let word = c.is_ascii_alphanumeric() || c == b'_' || c >= 0x80;
            if word {
                if !in_word {
                    tokens += 1;
                }
                in_word = true;
            } else {
                in_word = false;
                if !c.is_ascii_whitespace() {
                    tokens += 1;
                }
            }
            if tokens > MAX_TAG_TOKENS {
                let line = source[..start].matches('\n').count() + 1;
                return Err(Error::Checkpoint(format!(
                    "the checkpoint's chat template is refused: its tag on line {line} has more than \
                     {MAX_TAG_TOKENS} tokens (a chat template's longest has a few dozen; such chains \
                     exhaust the compiler's stack)"
                )));
            }
            i += 1;
        }
        i += close.len();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_output_cap_stops_a_writer() {
        use std::io::Write;
        let mut o = CappedOutput::new(4);
        o.write_all(b"abc").unwrap();
        assert!(o.write_all(b"de").is_err());
        assert!(o.overflowed());
    }

    #[test]
    fn caps_grow_with_the_messages() {
        let small = output_cap(&[Message::text("user", "hi")]);
        let big = output_cap(&[Message::text("user", &"x".repeat(1 << 20))]);
        assert!(big >= small + (4 << 20) - 8);
    }
    #[test]
    fn tags_are_counted_outside_strings_and_comments() {
        let chain = |n: usize| format!("a\nb\n{{{{ {} 1 }}}}", "1 ~ ".repeat(n));
        assert!(check_template_shape(&chain(MAX_TAG_TOKENS / 2 - 1)).is_ok());
        let e = check_template_shape(&chain(MAX_TAG_TOKENS))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3"), "{e}");
        // Long strings and comments are not chains.
        let text = format!(
            "{{{{ '{}' }}}}{{# {} #}}",
            "~ ".repeat(100_000),
            "~ ".repeat(100_000)
        );
        assert!(check_template_shape(&text).is_ok());
        let stmt = format!("{{% set x = {} 1 %}}", "y.".repeat(MAX_TAG_TOKENS));
        assert!(check_template_shape(&stmt).is_err());
        assert!(check_template_shape("{{ unterminated").is_ok());
    }

    /// The deepest chains the tag limit lets through compile on a sixteenth of [`COMPILE_STACK`], for
    /// each chain minijinja builds in a loop.
    #[test]
    fn chains_at_the_tag_limit_compile() {
        let n = MAX_TAG_TOKENS / 2 - 2;
        for body in [
            "1 ~ ".repeat(n) + "1",
            "x".to_string() + &".a".repeat(n),
            "1".to_string() + &"|abs".repeat(n),
        ] {
            let text = format!("{{{{ {body} }}}}");
            check_template_shape(&text).unwrap();
            std::thread::Builder::new()
                .stack_size(COMPILE_STACK / 16)
                .spawn(move || {
                    let mut env = minijinja::Environment::new();
                    env.add_template_owned("t", text).unwrap();
                })
                .unwrap()
                .join()
                .unwrap();
        }
    }
}

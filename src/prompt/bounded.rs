//! Keeping a checkpoint's chat template and tokenizer within bounded time and memory.
//!
//! The template is code from the checkpoint. Three bounds apply:
//! - **time**: minijinja's fuel, [`TEMPLATE_FUEL`] instructions per render (a render of the released
//!   templates takes a few hundred), so nested `range(100000)` loops, or a loop over the user's text, stop
//!   with an error instead of holding the worker;
//! - **output**: [`CappedOutput`] stops a render that writes more than [`output_cap`];
//! - **memory** inside a render (a string doubled 40 times never reaches the output): minijinja has no bound
//!   for it, so [`vet`] renders and tokenises a probe conversation once at load, in a forked child under an
//!   address-space limit and a deadline. A template or tokenizer that needs more is refused before the model
//!   loads. This catches what the conversation does not steer; a template that blows up only on particular
//!   user text is still bounded in time by the fuel, not in memory.

use super::{ContentPart, Message, PromptBuilder};
use crate::error::{Error, Result};

/// Template instructions per render.
pub const TEMPLATE_FUEL: u64 = 2_000_000;

/// Largest rendered prompt for `messages`: 1 MiB of markup plus four times their text (templates add a few
/// hundred bytes per message; none repeats the text more than once).
pub fn output_cap(messages: &[Message]) -> usize {
    let text: usize = messages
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
        .sum();
    (1 << 20) + text.saturating_mul(4)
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

/// Memory the probe may use beyond what the process has mapped already.
const PROBE_MEMORY: u64 = 1 << 30;
/// Time the probe may take (a real template and tokenizer take milliseconds).
const PROBE_DEADLINE: std::time::Duration = std::time::Duration::from_secs(10);

/// The probe: a system prompt, and a user turn with a screenshot and an instruction long enough that a
/// normalizer or template that multiplies text shows it.
fn probe_messages() -> Vec<Message> {
    let mut instruction = String::from("click the blue Save button «OK» — 保存 ");
    while instruction.len() < 16 << 10 {
        instruction.push_str("then the next field, 12345; ");
    }
    vec![
        Message::text("system", "You are a GUI grounding assistant."),
        Message::parts(
            "user",
            vec![ContentPart::Image, ContentPart::Text { text: instruction }],
        ),
    ]
}

/// Renders and tokenises the probe in a forked child with [`PROBE_MEMORY`] more address space and
/// [`PROBE_DEADLINE`]; a child that is killed (out of memory, out of time) means the checkpoint's template or
/// tokenizer is refused. A render that merely fails (the template raises for this conversation) is left for
/// requests to report. Linux only; elsewhere the fuel and output caps alone apply.
pub fn vet(builder: &PromptBuilder) -> Result<()> {
    #[cfg(target_os = "linux")]
    {
        vet_in_child(builder)
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = builder;
        Ok(())
    }
}

#[cfg(target_os = "linux")]
fn vet_in_child(builder: &PromptBuilder) -> Result<()> {
    let messages = probe_messages();
    let mapped = std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        // SAFETY: sysconf only reads a system setting.
        .map(|pages| pages * (unsafe { libc::sysconf(libc::_SC_PAGESIZE) }.max(4096) as u64));
    let Some(mapped) = mapped else {
        return Ok(());
    };
    // The child writes one byte here once the template has rendered, so a child killed afterwards points at
    // the tokenizer rather than the template.
    let mut pipe = [0i32; 2];
    // SAFETY: a fresh pipe for our child.
    if unsafe { libc::pipe(pipe.as_mut_ptr()) } != 0 {
        return Ok(());
    }
    let [read_end, write_end] = pipe;
    // SAFETY: the child only allocates (glibc's malloc is reset for the child by fork), renders and
    // tokenises with objects this thread owns, and leaves with `_exit`, running no destructors or atexit
    // handlers of the parent's state; it never logs or touches locks other threads may hold.
    let pid = unsafe { libc::fork() };
    if pid < 0 {
        // No process to spare: the fuel and output caps still apply.
        // SAFETY: our own descriptors.
        unsafe {
            libc::close(read_end);
            libc::close(write_end);
        }
        return Ok(());
    }
    if pid == 0 {
        let limit = libc::rlimit {
            rlim_cur: mapped + PROBE_MEMORY,
            rlim_max: mapped + PROBE_MEMORY,
        };
        let secs = PROBE_DEADLINE.as_secs() + 1;
        let cpu = libc::rlimit {
            rlim_cur: secs,
            rlim_max: secs + 1,
        };
        // SAFETY: plain system calls on this process. stderr goes to /dev/null: the child's own report of
        // a failed allocation is not the user's business (the parent says what happened).
        unsafe {
            libc::setrlimit(libc::RLIMIT_AS, &limit);
            libc::setrlimit(libc::RLIMIT_CPU, &cpu);
            let null = libc::open(c"/dev/null".as_ptr(), libc::O_WRONLY);
            if null >= 0 {
                libc::dup2(null, 2);
            }
        }
        let code = match builder.render(&messages) {
            Ok(text) => {
                // SAFETY: one byte to our own pipe.
                unsafe { libc::write(write_end, b"r".as_ptr().cast(), 1) };
                match builder.tokenizer.encode(text.as_str(), false) {
                    Ok(_) => 0,
                    Err(_) => 1,
                }
            }
            Err(Error::Checkpoint(_)) => 2,
            Err(_) => 1,
        };
        // SAFETY: ends the child at once.
        unsafe { libc::_exit(code) }
    }
    // SAFETY: the parent's copy of the write end is not needed; the read end is ours alone, owned (and closed
    // on every path) by this File.
    unsafe { libc::close(write_end) };
    let mut from_child =
        unsafe { <std::fs::File as std::os::fd::FromRawFd>::from_raw_fd(read_end) };
    // Read once the child has exited or been killed, so it does not block (a closed write end gives 0).
    let mut rendered = || std::io::Read::read(&mut from_child, &mut [0u8; 1]).is_ok_and(|n| n == 1);
    let which = |rendered: bool| {
        if rendered {
            "its tokenizer (tokenizer.json: normalizer, pre-tokenizer or model), tokenising the rendered prompt"
        } else {
            "its chat template, rendering"
        }
    };
    let start = std::time::Instant::now();
    let mut status = 0;
    loop {
        // SAFETY: waits for our own child.
        let r = unsafe { libc::waitpid(pid, &mut status, libc::WNOHANG) };
        if r == pid {
            break;
        }
        if r < 0 {
            return Ok(());
        }
        if start.elapsed() > PROBE_DEADLINE {
            // SAFETY: our own child.
            unsafe {
                libc::kill(pid, libc::SIGKILL);
                libc::waitpid(pid, &mut status, 0);
            }
            return Err(Error::Checkpoint(format!(
                "the checkpoint is refused: {} a short conversation, did not finish in {} s (a real one \
                 takes milliseconds)",
                which(rendered()),
                PROBE_DEADLINE.as_secs()
            )));
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let rendered = rendered();
    if libc::WIFSIGNALED(status) {
        return Err(Error::Checkpoint(format!(
            "the checkpoint is refused: {} a short conversation, needed more than {} MiB of memory or {} s \
             (stopped by signal {}; a real one needs a few MiB and milliseconds)",
            which(rendered),
            PROBE_MEMORY >> 20,
            PROBE_DEADLINE.as_secs(),
            libc::WTERMSIG(status)
        )));
    }
    if libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 2 {
        // Over the fuel or output cap on the probe itself: say so now rather than at every request.
        return builder.render(&messages).map(|_| ());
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
}

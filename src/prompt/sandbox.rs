//! The child process that renders chat templates and tokenises prompts for a
//! [`PromptBuilder`] within bounded memory and time (Linux).
//!
//! minijinja cannot bound what a render allocates and a tokenizer rule can multiply text, so neither runs
//! in the server's own process: a child forked when the builder is made (before the weights load, so it is
//! small) answers one request at a time over a socket, under an address-space limit of [`SANDBOX_MEMORY`]
//! beyond what it inherited and within [`SANDBOX_DEADLINE`]. A request that makes it run out of either
//! gets an error naming the template or the tokenizer, and the next request a fresh child; the server never
//! sees the allocation. At load a probe conversation goes through the same child, so a template or
//! tokenizer that blows up on any conversation is refused before the weights load. It fails closed: no
//! reply is a refusal, whatever `waitpid` says (SIGCHLD may be ignored), and a child that cannot be made
//! is an error, not an unbounded render.

use super::{ContentPart, Message, PromptBuilder};
use crate::error::{Error, Result};

/// Memory the sandbox may allocate beyond what it inherited.
pub const SANDBOX_MEMORY: u64 = 1 << 30;
/// Time one render and tokenisation may take in the sandbox (fuel stops a template in well under a
/// second; tokenising a prompt of a few MiB takes about one).
pub const SANDBOX_DEADLINE: std::time::Duration = std::time::Duration::from_secs(20);

/// Text above this many bytes makes a child that dies the request's fault (400), not the checkpoint's.
const LONG_TEXT: usize = 1 << 20;

/// A rendered prompt and its token ids (placeholders not yet expanded).
pub type Rendered = (String, Vec<u32>);

/// The process that renders and tokenises for a [`PromptBuilder`] (Linux; elsewhere the builder renders
/// in its own process under the fuel and output caps alone).
pub struct Sandbox {
    child: std::sync::Mutex<Option<Child>>,
}

struct Child {
    pid: i32,
    sock: std::os::unix::net::UnixStream,
}

impl Child {
    /// Whether the child has closed its end (it is gone): a peek that reads end-of-file.
    fn is_gone(&self) -> bool {
        use std::os::fd::AsRawFd;
        let mut b = [0u8; 1];
        // SAFETY: a non-blocking peek into a local buffer on our own socket.
        let n = unsafe {
            libc::recv(
                self.sock.as_raw_fd(),
                b.as_mut_ptr().cast(),
                1,
                libc::MSG_PEEK | libc::MSG_DONTWAIT,
            )
        };
        n == 0
    }
}

impl Drop for Child {
    fn drop(&mut self) {
        // The child leaves on EOF; the kill covers a child stuck in a render. Reaping may fail (SIGCHLD
        // ignored: the kernel reaped it), which is fine.
        let _ = self.sock.shutdown(std::net::Shutdown::Both);
        // SAFETY: signals and reaps our own child.
        unsafe {
            libc::kill(self.pid, libc::SIGKILL);
            libc::waitpid(self.pid, std::ptr::null_mut(), 0);
        }
    }
}

/// Where a sandboxed request failed.
enum Failure {
    /// The child said: an error of the template or tokenizer, reported as such.
    Said(Error),
    /// The child died or went silent (memory, time): `rendered` when the template had finished.
    Died { rendered: bool },
}

impl Sandbox {
    /// Forks the child for `builder` (when the builder is made, before the weights load, so the child is
    /// small) and passes the probe conversation through it. Fails, refusing the
    /// checkpoint, when no child can be made or the probe kills it.
    pub fn start(builder: &PromptBuilder) -> Result<Self> {
        let sandbox = Self {
            child: std::sync::Mutex::new(None),
        };
        sandbox.vet(builder)?;
        Ok(sandbox)
    }

    /// Renders and tokenises `messages` in the child, forking a new one if the last one died.
    pub fn encode(&self, builder: &PromptBuilder, messages: &[Message]) -> Result<Rendered> {
        let text = super::bounded::text_bytes(messages);
        match self.run(builder, messages) {
            Ok(r) => Ok(r),
            Err(Failure::Said(e)) => Err(e),
            // Megabytes of text are the request's doing, not the checkpoint's: a grounding prompt is a few
            // kilobytes, and tokenising tens of megabytes can need more than the child's memory by itself.
            Err(Failure::Died { .. }) if text > LONG_TEXT => Err(Error::Input(format!(
                "the messages hold {text} bytes of text, more than can be rendered and tokenised within {} MiB \
                 and {} s: shorten the text",
                SANDBOX_MEMORY >> 20,
                SANDBOX_DEADLINE.as_secs(),
            ))),
            Err(Failure::Died { rendered }) => Err(Error::Checkpoint(format!(
                "{} this request needed more than {} MiB of memory or {} s and was stopped (the server \
                 goes on; a real one needs a few MiB and milliseconds): the checkpoint's {} misbehaves \
                 on this text",
                stage(rendered),
                SANDBOX_MEMORY >> 20,
                SANDBOX_DEADLINE.as_secs(),
                if rendered { "tokenizer" } else { "chat template" }
            ))),
        }
    }

    /// The load-time check: the probe conversation must go through; a child that dies on it refuses the
    /// checkpoint, and so does a template over its fuel or output cap on it. A template that merely raises
    /// for this conversation is left for requests to report.
    fn vet(&self, builder: &PromptBuilder) -> Result<()> {
        match self.run(builder, &probe_messages()) {
            Ok(_) | Err(Failure::Said(Error::Prompt(_))) => Ok(()),
            Err(Failure::Said(e)) => Err(e),
            Err(Failure::Died { rendered }) => Err(Error::Checkpoint(format!(
                "the checkpoint is refused: {} a short conversation, needed more than {} MiB of memory or \
                 {} s (a real one needs a few MiB and milliseconds)",
                stage(rendered),
                SANDBOX_MEMORY >> 20,
                SANDBOX_DEADLINE.as_secs(),
            ))),
        }
    }

    fn run(
        &self,
        builder: &PromptBuilder,
        messages: &[Message],
    ) -> std::result::Result<Rendered, Failure> {
        let mut slot = self.child.lock().unwrap_or_else(|p| p.into_inner());
        // A child that ended between requests (its parent thread exited: PR_SET_PDEATHSIG follows the
        // thread) is replaced before this request is sent, so the request does not pay for it.
        if slot.as_ref().is_some_and(Child::is_gone) {
            *slot = None;
        }
        if slot.is_none() {
            *slot = Some(spawn(builder).map_err(Failure::Said)?);
        }
        let child = slot.as_mut().expect("just made");
        let result = exchange(&mut child.sock, messages);
        if matches!(result, Err(Failure::Died { .. })) {
            // Killed and reaped by Drop; the next request forks a fresh child.
            *slot = None;
        }
        result
    }
}

fn stage(rendered: bool) -> &'static str {
    if rendered {
        "its tokenizer (tokenizer.json: normalizer, pre-tokenizer or model), tokenising the rendered prompt of"
    } else {
        "its chat template, rendering"
    }
}

/// One request to the child: `[len u32][messages JSON]`; the child answers `R` once rendered, then
/// `[0][text len][text][n][ids]` or `[1 checkpoint | 2 prompt | 3 internal][len][message]`.
fn exchange(
    sock: &mut std::os::unix::net::UnixStream,
    messages: &[Message],
) -> std::result::Result<Rendered, Failure> {
    use std::io::{Read, Write};
    let died = |rendered| Failure::Died { rendered };
    let json = serde_json::to_vec(messages)
        .map_err(|e| Failure::Said(Error::Internal(format!("messages: {e}"))))?;
    let deadline = std::time::Instant::now() + SANDBOX_DEADLINE;
    let mut rendered = false;
    let _ = sock.set_write_timeout(Some(SANDBOX_DEADLINE));
    sock.write_all(&(json.len() as u32).to_le_bytes())
        .and_then(|_| sock.write_all(&json))
        .map_err(|_| died(false))?;
    let mut read_exact = |buf: &mut [u8], rendered: bool| -> std::result::Result<(), Failure> {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() {
            return Err(died(rendered));
        }
        let _ = sock.set_read_timeout(Some(left));
        // End of file, a timeout or an error: the child is gone or stuck.
        sock.read_exact(buf).map_err(|_| died(rendered))
    };
    let mut tag = [0u8; 1];
    read_exact(&mut tag, false)?;
    if tag[0] == b'R' {
        rendered = true;
        read_exact(&mut tag, rendered)?;
    }
    let mut len = [0u8; 4];
    read_exact(&mut len, rendered)?;
    let mut payload = vec![0u8; u32::from_le_bytes(len) as usize];
    read_exact(&mut payload, rendered)?;
    let text = |b: Vec<u8>| String::from_utf8(b).map_err(|_| died(rendered));
    match tag[0] {
        0 => {
            let text = text(payload)?;
            read_exact(&mut len, rendered)?;
            let n = u32::from_le_bytes(len) as usize;
            let mut raw = vec![0u8; n * 4];
            read_exact(&mut raw, rendered)?;
            let ids = raw
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            Ok((text, ids))
        }
        1 => Err(Failure::Said(Error::Checkpoint(text(payload)?))),
        2 => Err(Failure::Said(Error::Prompt(text(payload)?))),
        3 => Err(Failure::Said(Error::Internal(text(payload)?))),
        _ => Err(died(rendered)),
    }
}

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

/// Bytes the process has mapped now (`/proc/self/statm`).
fn mapped_bytes() -> Result<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm")
        .map_err(|e| Error::Internal(format!("cannot read /proc/self/statm: {e}")))?;
    let pages: u64 = statm
        .split_whitespace()
        .next()
        .and_then(|p| p.parse().ok())
        .ok_or_else(|| Error::Internal(format!("/proc/self/statm is {statm:?}")))?;
    // SAFETY: sysconf only reads a system setting.
    let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) }.max(4096) as u64;
    Ok(pages * page)
}

fn spawn(builder: &PromptBuilder) -> Result<Child> {
    let refuse = |what: &str, e: std::io::Error| {
        Error::Internal(format!(
            "cannot start the process that renders the chat template within bounded memory ({what}: {e}); \
             without it no prompt is rendered"
        ))
    };
    let mapped = mapped_bytes()?;
    let (parent_end, child_end) =
        std::os::unix::net::UnixStream::pair().map_err(|e| refuse("socketpair", e))?;
    use std::os::fd::AsRawFd;
    let keep = child_end.as_raw_fd();
    // SAFETY: the child only allocates (glibc resets malloc's locks in the child), renders and tokenises
    // with objects this thread owns, and leaves with `_exit`, running no destructors or atexit handlers of
    // the parent's state; it never logs or touches locks other threads may hold.
    let pid = unsafe { libc::fork() };
    if pid < 0 {
        return Err(refuse("fork", std::io::Error::last_os_error()));
    }
    if pid == 0 {
        drop(parent_end);
        child_main(builder, child_end, keep, mapped)
    }
    drop(child_end);
    Ok(Child {
        pid,
        sock: parent_end,
    })
}

/// The child: limits itself, then answers requests until its parent closes the socket.
fn child_main(
    builder: &PromptBuilder,
    mut sock: std::os::unix::net::UnixStream,
    keep: i32,
    mapped: u64,
) -> ! {
    use std::io::{Read, Write};
    // SAFETY: plain system calls on this process.
    unsafe {
        // Dies with its parent, and takes default actions on the signals the parent handles.
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
        for sig in [libc::SIGCHLD, libc::SIGTERM, libc::SIGINT, libc::SIGPIPE] {
            libc::signal(sig, libc::SIG_DFL);
        }
        let limit = libc::rlimit {
            rlim_cur: mapped + SANDBOX_MEMORY,
            rlim_max: mapped + SANDBOX_MEMORY,
        };
        libc::setrlimit(libc::RLIMIT_AS, &limit);
        // stderr goes to /dev/null: the child's own report of a failed allocation is not the user's
        // business (the parent says what happened).
        let null = libc::open(c"/dev/null".as_ptr(), libc::O_RDWR);
        if null >= 0 {
            libc::dup2(null, 2);
            libc::close(null);
        }
        // Holds none of the parent's descriptors (its listening socket above all, which would keep the
        // port open after the parent is gone).
        for fd in 3..keep {
            libc::close(fd);
        }
        if libc::syscall(libc::SYS_close_range, keep + 1, u32::MAX, 0) != 0 {
            for fd in keep + 1..65_536 {
                libc::close(fd);
            }
        }
    }
    let mut len = [0u8; 4];
    while sock.read_exact(&mut len).is_ok() {
        let mut json = vec![0u8; u32::from_le_bytes(len) as usize];
        if sock.read_exact(&mut json).is_err() {
            break;
        }
        let reply = |tag: u8, payload: &[u8], sock: &mut std::os::unix::net::UnixStream| {
            let mut out = Vec::with_capacity(payload.len() + 5);
            out.push(tag);
            out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
            out.extend_from_slice(payload);
            sock.write_all(&out)
        };
        let sent = match serde_json::from_slice::<Vec<Message>>(&json) {
            Err(e) => reply(3, format!("messages: {e}").as_bytes(), &mut sock),
            Ok(messages) => match builder.render_here(&messages) {
                Err(e) => {
                    let (tag, m) = match e {
                        Error::Checkpoint(m) => (1, m),
                        Error::Prompt(m) => (2, m),
                        e => (3, e.to_string()),
                    };
                    reply(tag, m.as_bytes(), &mut sock)
                }
                Ok(text) => sock.write_all(b"R").and_then(|_| {
                    match builder.tokenizer.encode(text.as_str(), false) {
                        Ok(enc) => {
                            let ids = enc.get_ids();
                            let mut tail = Vec::with_capacity(4 + ids.len() * 4);
                            tail.extend_from_slice(&(ids.len() as u32).to_le_bytes());
                            for id in ids {
                                tail.extend_from_slice(&id.to_le_bytes());
                            }
                            reply(0, text.as_bytes(), &mut sock).and_then(|_| sock.write_all(&tail))
                        }
                        Err(e) => reply(2, format!("tokenizer failed: {e}").as_bytes(), &mut sock),
                    }
                }),
            },
        };
        if sent.is_err() {
            break;
        }
    }
    // SAFETY: ends the child at once.
    unsafe { libc::_exit(0) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn builder() -> PromptBuilder {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/qwen2.5-vl-tokenizer");
        PromptBuilder::from_dir(&dir, 151_655).unwrap()
    }

    /// A builder made on a thread that has since exited (its sandbox child got PR_SET_PDEATHSIG) still
    /// renders its first request: the gone child is replaced before the request is sent.
    #[test]
    fn a_builder_outlives_the_thread_that_made_it() {
        let b = std::thread::spawn(builder).join().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(200));
        let m = [Message::text("user", "click the save button")];
        let text = b.render(&m).unwrap();
        assert!(text.contains("click the save button"), "{text}");
    }

    /// Renders in the sandbox equal renders in this process, ids included.
    #[test]
    fn the_sandbox_renders_as_this_process_does() {
        let b = builder();
        let m = [
            Message::text("system", "You locate elements."),
            Message::parts(
                "user",
                vec![
                    ContentPart::Image,
                    ContentPart::Text {
                        text: "the «OK» button — 保存".into(),
                    },
                ],
            ),
        ];
        let (text, ids) = b.render_and_tokenize(&m).unwrap();
        assert_eq!(text, b.render_here(&m).unwrap());
        let here = b.tokenizer.encode(text.as_str(), false).unwrap();
        assert_eq!(ids, here.get_ids());
    }
}

//! Opening a checkpoint's files as untrusted input: regular files only, inside the checkpoint folder after
//! symlinks are resolved, and no larger than any real file of their kind.
//!
//! Checkpoints come from the hub, from mirrors and from colleagues' folders. Every file gta1 reads from one goes
//! through [`open`] or [`read`], so that a FIFO cannot block the load, `/dev/zero` cannot fill the memory, and
//! an index naming `/etc/passwd` (or a symlink to it) is refused before a byte of it is read. Errors name the
//! file and the rule it broke; they never quote a foreign file's contents.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

/// What a checkpoint file is, for its size cap. The caps are far above any released checkpoint's files (the
/// Qwen2.5-VL `tokenizer.json` is 7 MB, a tiktoken BPE 2–3 MB, a chat template a few KB) and far below what
/// would strain the memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `config.json`, `preprocessor_config.json`, `generation_config.json`, `tokenizer_config.json`,
    /// `chat_template.json`, `model.safetensors.index.json`, `vocab.json`.
    Json,
    /// `tokenizer.json`, `merges.txt`, `tiktoken.model`.
    Tokenizer,
    /// `chat_template.jinja`, `tokenization_*.py`.
    Source,
    /// A safetensors shard: opened, not read whole; its header is checked against its length.
    Shard,
}

impl Kind {
    /// Largest accepted size in bytes.
    pub fn cap(self) -> u64 {
        match self {
            Kind::Json | Kind::Tokenizer => 64 << 20,
            Kind::Source => 4 << 20,
            // 1 TiB: larger than any shard (the released ones are 4–10 GB), small enough that size sums of a
            // few thousand shards cannot overflow.
            Kind::Shard => 1 << 40,
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Kind::Json => "a JSON config",
            Kind::Tokenizer => "a tokenizer file",
            Kind::Source => "a chat template or tokenizer source",
            Kind::Shard => "a safetensors shard",
        }
    }
}

/// A file name that may be joined to a checkpoint folder: one plain component, no separators, not `.`/`..`,
/// no control characters. What the index's `weight_map` and the hub's file lists must give.
pub fn check_plain_name(name: &str, what: &str) -> Result<()> {
    let bad = name.is_empty()
        || name == "."
        || name == ".."
        || name.len() > 255
        || name
            .chars()
            .any(|c| c == '/' || c == '\\' || c.is_control());
    if bad {
        return Err(Error::Weights(format!(
            "{what} names the file {name:?}: checkpoint files must be plain names inside the checkpoint \
             folder (no `/`, `\\`, `..` or control characters)"
        )));
    }
    Ok(())
}

/// Whether `real` (a canonical path) may be read as a file of the checkpoint folder `dir`: it lies directly in
/// the folder, or, for a Hugging Face cache snapshot (`…/models--o--n/snapshots/<commit>/`), in that
/// repository's `blobs/` folder, where the snapshot's symlinks point.
fn inside(real: &Path, real_dir: &Path) -> bool {
    if real.parent() == Some(real_dir) {
        return true;
    }
    let repo = real_dir
        .parent()
        .filter(|s| s.file_name().is_some_and(|n| n == "snapshots"))
        .and_then(Path::parent);
    repo.is_some_and(|repo| real.parent() == Some(repo.join("blobs").as_path()))
}

/// Opens `path`, a file of a checkpoint folder (its parent), after checking it is a regular file inside that
/// folder and within `kind`'s size cap. Returns the file and its length.
///
/// The place is checked on the opened descriptor itself (where `/proc/self/fd` says it is; elsewhere its
/// device and inode against the checked path), so a symlink flipped between the check and the open cannot
/// make it read a file outside. A hard link cannot be told from the file it links to: a file with more than
/// one link outside a hub cache is read, with a warning.
pub fn open(path: &Path, kind: Kind) -> Result<(File, u64)> {
    let refuse = |why: String| Error::Config {
        path: path.to_path_buf(),
        message: why,
    };
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let real_dir = dir.canonicalize().map_err(|e| Error::io(dir, e))?;
    let outside = |real: &Path| {
        refuse(format!(
            "resolves to {}, outside the checkpoint folder {}: a checkpoint's files must lie in its folder \
             (or, in a Hugging Face cache snapshot, in the repository's blobs/)",
            real.display(),
            real_dir.display()
        ))
    };
    let real = path.canonicalize().map_err(|e| Error::io(path, e))?;
    if !inside(&real, &real_dir) {
        return Err(outside(&real));
    }
    // Opened without blocking (a FIFO would wait for a writer forever); the type and size are checked on the
    // opened file itself.
    use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
        .map_err(|e| Error::io(path, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    match opened_path(&file) {
        Some(opened) if !inside(&opened, &real_dir) => return Err(outside(&opened)),
        Some(_) => {}
        None => {
            let checked = std::fs::metadata(&real).map_err(|e| Error::io(&real, e))?;
            if (checked.dev(), checked.ino()) != (meta.dev(), meta.ino()) {
                return Err(refuse(
                    "changed while it was opened (it is not the file that was checked): refused"
                        .into(),
                ));
            }
        }
    }
    if !meta.file_type().is_file() {
        return Err(refuse(format!(
            "is not a regular file ({}); a checkpoint's files must be plain files",
            file_type_name(&meta.file_type())
        )));
    }
    if meta.nlink() > 1 && real.parent() == Some(real_dir.as_path()) {
        tracing::warn!(
            "{} has {} hard links: it may be a file from outside the checkpoint folder (a hard link cannot \
             be told apart from the file it links to); it is read",
            path.display(),
            meta.nlink()
        );
    }
    let len = meta.len();
    if len > kind.cap() {
        return Err(refuse(format!(
            "is {len} bytes; {} is at most {} bytes",
            kind.describe(),
            kind.cap()
        )));
    }
    Ok((file, len))
}

/// Where an open file really is (Linux: `/proc/self/fd/N`); `None` where that cannot be read.
fn opened_path(file: &File) -> Option<PathBuf> {
    use std::os::fd::AsRawFd;
    let p = std::fs::read_link(format!("/proc/self/fd/{}", file.as_raw_fd())).ok()?;
    p.is_absolute().then_some(p)
}

fn file_type_name(t: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a file"
    }
}

/// Reads a whole checkpoint file ([`open`]'s checks, and at most the cap even if the file grows meanwhile).
pub fn read(path: &Path, kind: Kind) -> Result<Vec<u8>> {
    let (file, len) = open(path, kind)?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(kind.cap() + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > kind.cap() {
        return Err(Error::Config {
            path: path.to_path_buf(),
            message: format!("grew past {} bytes while being read", kind.cap()),
        });
    }
    Ok(bytes)
}

/// [`read`] as UTF-8 text.
pub fn read_text(path: &Path, kind: Kind) -> Result<String> {
    String::from_utf8(read(path, kind)?).map_err(|e| Error::Config {
        path: path.to_path_buf(),
        message: format!(
            "is not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ),
    })
}

/// Whether the checkpoint has a file of this name: anything there, even a dangling symlink or a FIFO, counts,
/// so that a broken file is refused by [`open`] rather than silently skipped.
pub fn present(path: &Path) -> bool {
    path.symlink_metadata().is_ok()
}

/// `dir/name` for a name from a file of the checkpoint (index, hub listing), after [`check_plain_name`].
pub fn join_plain(dir: &Path, name: &str, what: &str) -> Result<PathBuf> {
    check_plain_name(name, what)?;
    Ok(dir.join(name))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> crate::test_util::ScratchDir {
        crate::test_util::ScratchDir::new("gta1-files", tag)
    }

    #[test]
    fn regular_files_inside_the_folder_are_read() {
        let d = scratch("ok");
        std::fs::write(d.join("config.json"), "{}").unwrap();
        assert_eq!(read_text(&d.join("config.json"), Kind::Json).unwrap(), "{}");
        // A symlink to a sibling stays inside.
        std::os::unix::fs::symlink("config.json", d.join("alias.json")).unwrap();
        assert_eq!(read(&d.join("alias.json"), Kind::Json).unwrap(), b"{}");
    }

    #[test]
    fn fifos_devices_and_outside_files_are_refused_at_once() {
        let d = scratch("bad");
        let fifo = d.join("config.json");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let t = std::time::Instant::now();
        let e = read(&fifo, Kind::Json).unwrap_err().to_string();
        assert!(e.contains("a FIFO"), "{e}");
        assert!(t.elapsed().as_secs() < 2);
        for (name, target) in [("zero.json", "/dev/zero"), ("passwd.json", "/etc/passwd")] {
            std::os::unix::fs::symlink(target, d.join(name)).unwrap();
            let e = read(&d.join(name), Kind::Json).unwrap_err().to_string();
            assert!(e.contains("outside the checkpoint folder"), "{e}");
            assert!(!e.contains("root:"), "{e}");
        }
        std::fs::create_dir(d.join("sub.json")).unwrap();
        let e = read(&d.join("sub.json"), Kind::Json)
            .unwrap_err()
            .to_string();
        assert!(e.contains("directory"), "{e}");
    }

    #[test]
    fn files_over_their_cap_are_refused_without_reading_them() {
        let d = scratch("big");
        let f = File::create(d.join("chat_template.jinja")).unwrap();
        f.set_len(Kind::Source.cap() + 1).unwrap();
        let e = read(&d.join("chat_template.jinja"), Kind::Source)
            .unwrap_err()
            .to_string();
        assert!(e.contains("is at most"), "{e}");
    }

    #[test]
    fn hub_snapshots_may_point_into_their_blobs() {
        let d = scratch("hub");
        let snap = d.join("models--o--n/snapshots/abc");
        std::fs::create_dir_all(&snap).unwrap();
        std::fs::create_dir_all(d.join("models--o--n/blobs")).unwrap();
        std::fs::write(d.join("models--o--n/blobs/e1"), "{}").unwrap();
        std::os::unix::fs::symlink("../../blobs/e1", snap.join("config.json")).unwrap();
        assert_eq!(read(&snap.join("config.json"), Kind::Json).unwrap(), b"{}");
        // ... but not into another repository's blobs.
        std::fs::create_dir_all(d.join("models--x--y/blobs")).unwrap();
        std::fs::write(d.join("models--x--y/blobs/e2"), "{}").unwrap();
        std::os::unix::fs::symlink("../../../models--x--y/blobs/e2", snap.join("other.json"))
            .unwrap();
        assert!(read(&snap.join("other.json"), Kind::Json).is_err());
    }

    #[test]
    fn only_plain_names_join() {
        for bad in ["../x", "/etc/passwd", "a/b", "..", "", "a\nb", "a\\b"] {
            assert!(check_plain_name(bad, "the index").is_err(), "{bad:?}");
        }
        check_plain_name("model-00001-of-00002.safetensors", "the index").unwrap();
    }
    /// A symlink flipped between a file inside and one outside, while it is being read: the check is on
    /// the opened descriptor, so no read ever returns the outside file's bytes.
    #[test]
    fn a_symlink_flipped_during_the_open_never_reads_outside() {
        let d = scratch("flip");
        let folder = d.join("ckpt");
        std::fs::create_dir_all(&folder).unwrap();
        std::fs::write(folder.join("real.json"), "inside").unwrap();
        std::fs::write(d.join("secret.json"), "OUTSIDE").unwrap();
        let link = folder.join("config.json");
        std::os::unix::fs::symlink("real.json", &link).unwrap();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let flipper = {
            let (stop, folder, secret) = (stop.clone(), folder.clone(), d.join("secret.json"));
            std::thread::spawn(move || {
                let mut i = 0u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    let tmp = folder.join(format!(".l{i}"));
                    let target: &Path = if i.is_multiple_of(2) {
                        &secret
                    } else {
                        Path::new("real.json")
                    };
                    std::os::unix::fs::symlink(target, &tmp).unwrap();
                    std::fs::rename(&tmp, folder.join("config.json")).unwrap();
                    i += 1;
                }
            })
        };
        let mut read_inside = 0;
        for _ in 0..2000 {
            match read_text(&link, Kind::Json) {
                Ok(text) => {
                    assert_eq!(text, "inside");
                    read_inside += 1;
                }
                Err(e) => assert!(
                    e.to_string().contains("outside") || e.to_string().contains("cannot read"),
                    "{e}"
                ),
            }
        }
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        flipper.join().unwrap();
        assert!(read_inside > 0);
    }
}

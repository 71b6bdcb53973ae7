//! The prefix KV cache: keys and values of recent prompts, so a prompt that starts like an earlier one (GTA1's
//! agent: system prompt + the same screenshot, a new instruction; `n > 1`; several instructions on one
//! screenshot) only runs its new tokens.
//!
//! A prompt's key is its token ids with each image token replaced by (image identity, index within the image):
//! two prompts share a prefix exactly when their tokens and images agree up to there, so the keys and values of
//! that prefix are the same (the decoder is causal). Each entry belongs to a [`CacheDomain`] and is found only
//! by prompts of that domain. Entries are copies, bounded by bytes, evicted least recently used first.

use crate::error::{Error, Result};
use crate::model::PrefixKv;
use crate::pipeline::{CacheDomain, ImageRef};
use std::sync::Arc;

/// One position of a prompt key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum KeyItem {
    Token(u32),
    /// The `index`-th image token of the image with this identity (SHA-256 of bytes and pixel budget).
    Image {
        image: [u8; 32],
        index: u32,
    },
}

/// The key of `ids`, whose runs of `image_token` belong to `images` in order.
pub fn key(ids: &[u32], image_token: u32, images: &[&ImageRef]) -> Result<Vec<KeyItem>> {
    let mut out = Vec::with_capacity(ids.len());
    let mut img = 0usize;
    let mut i = 0usize;
    while i < ids.len() {
        if ids[i] != image_token {
            out.push(KeyItem::Token(ids[i]));
            i += 1;
            continue;
        }
        let mut j = i;
        while j < ids.len() && ids[j] == image_token {
            j += 1;
        }
        let r = images.get(img).ok_or_else(|| {
            Error::Input(format!(
                "the prompt has more image placeholders than the {} images sent",
                images.len()
            ))
        })?;
        out.extend((0..(j - i) as u32).map(|index| KeyItem::Image {
            image: r.key,
            index,
        }));
        img += 1;
        i = j;
    }
    Ok(out)
}

pub struct PrefixEntry {
    domain: CacheDomain,
    key: Vec<KeyItem>,
    pub kv: PrefixKv,
    bytes: usize,
}

pub struct PrefixCache {
    budget: usize,
    used: usize,
    /// Most recently used last.
    entries: Vec<Arc<PrefixEntry>>,
}

impl PrefixCache {
    pub fn new(budget_bytes: usize) -> Self {
        Self {
            budget: budget_bytes,
            used: 0,
            entries: Vec::new(),
        }
    }

    pub fn clear(&mut self) {
        self.entries.clear();
        self.used = 0;
    }

    pub fn budget(&self) -> usize {
        self.budget
    }

    pub fn enabled(&self) -> bool {
        self.budget > 0
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn bytes(&self) -> usize {
        self.used
    }

    /// The entry of `domain` sharing the longest prefix with `key`, and that length (none when nothing is
    /// shared). Other domains' entries are never looked at.
    pub fn longest(
        &mut self,
        domain: CacheDomain,
        key: &[KeyItem],
    ) -> Option<(Arc<PrefixEntry>, usize)> {
        let (i, n) = self
            .entries
            .iter()
            .enumerate()
            .filter(|(_, e)| e.domain == domain)
            .map(|(i, e)| (i, common_prefix(&e.key, key).min(e.kv.len())))
            .max_by_key(|&(i, n)| (n, i))?;
        if n == 0 {
            return None;
        }
        let e = self.entries.remove(i);
        self.entries.push(e.clone());
        Some((e, n))
    }

    /// Stores the keys and values of a prompt of `domain`. An entry of the same domain whose key is a prefix of
    /// this one is replaced (this one serves every prompt it served); an entry too large for the whole budget
    /// is not kept.
    pub fn insert(&mut self, domain: CacheDomain, key: Vec<KeyItem>, kv: PrefixKv) {
        let bytes = kv.bytes();
        if bytes > self.budget || key.is_empty() {
            return;
        }
        let mut used = self.used;
        self.entries.retain(|e| {
            let covered =
                e.domain == domain && e.key.len() <= key.len() && key[..e.key.len()] == e.key[..];
            if covered {
                used -= e.bytes;
            }
            !covered
        });
        self.used = used;
        while self.used + bytes > self.budget && !self.entries.is_empty() {
            let e = self.entries.remove(0);
            self.used -= e.bytes;
        }
        self.used += bytes;
        self.entries.push(Arc::new(PrefixEntry {
            domain,
            key,
            kv,
            bytes,
        }));
    }
}

fn common_prefix(a: &[KeyItem], b: &[KeyItem]) -> usize {
    a.iter().zip(b).take_while(|(x, y)| x == y).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::Size;
    use crate::preprocess::PixelBudget;

    fn image(k: u8) -> ImageRef {
        ImageRef {
            key: [k; 32],
            original: Size {
                width: 56,
                height: 56,
            },
            resized: Size {
                width: 56,
                height: 56,
            },
            grid_thw: [1, 4, 4],
            budget: PixelBudget {
                min_pixels: 1,
                max_pixels: 1 << 20,
            },
        }
    }

    #[test]
    fn keys_tell_images_apart_and_count_placeholders() {
        let (a, b) = (image(1), image(2));
        let ids = [5, 9, 9, 9, 6];
        let ka = key(&ids, 9, &[&a]).unwrap();
        let kb = key(&ids, 9, &[&b]).unwrap();
        assert_eq!(common_prefix(&ka, &kb), 1);
        assert_eq!(
            ka[3],
            KeyItem::Image {
                image: [1; 32],
                index: 2
            }
        );
        assert!(key(&[9, 5, 9], 9, &[&a]).is_err());
    }

    #[test]
    fn a_domain_never_finds_another_domains_prefix() {
        let (a, b) = (
            CacheDomain::of(&[("tenant", b"a")]),
            CacheDomain::of(&[("tenant", b"b")]),
        );
        assert_ne!(a, b);
        assert_ne!(a, CacheDomain::SHARED);
        let toks = |ids: &[u32]| ids.iter().map(|&t| KeyItem::Token(t)).collect::<Vec<_>>();
        let mut c = PrefixCache::new(1 << 20);
        c.insert(a, toks(&[1, 2, 3, 4]), PrefixKv::zeros(4));
        assert_eq!(c.longest(a, &toks(&[1, 2, 3, 9])).map(|(_, n)| n), Some(3));
        assert!(c.longest(b, &toks(&[1, 2, 3, 9])).is_none());
        assert!(c.longest(CacheDomain::SHARED, &toks(&[1, 2])).is_none());
        // b's own entry does not replace a's, though a's key is a prefix of it.
        c.insert(b, toks(&[1, 2, 3, 4, 5]), PrefixKv::zeros(5));
        assert_eq!(c.len(), 2);
        assert_eq!(
            c.longest(a, &toks(&[1, 2, 3, 4, 5])).map(|(_, n)| n),
            Some(4)
        );
        assert_eq!(
            c.longest(b, &toks(&[1, 2, 3, 4, 5])).map(|(_, n)| n),
            Some(5)
        );
        // Two private domains are distinct.
        assert_ne!(CacheDomain::private(), CacheDomain::private());
        // Labels and values are length-prefixed: ("ab", "c") is not ("a", "bc").
        assert_ne!(
            CacheDomain::of(&[("ab", b"c")]),
            CacheDomain::of(&[("a", b"bc")])
        );
    }
}

//! Buffer and image URIs to bytes: `data:` URIs, and files relative to the
//! scene, confined to its folder.
//!
//! Why the confinement: glTF defines a URI as relative to the file, and
//! scenes come from anywhere. Before it, an image URI of `/etc/hostname` or
//! `../../../../etc/hostname` was opened and read (refused only because it
//! did not decode), and a buffer URI like it would have been read as
//! geometry, that is, into a picture. `--allow-outside-uris` lifts it for
//! asset libraries that share textures between folders.

use std::path::Path;

/// The bytes a buffer or image URI names: a `data:` URI or a path relative
/// to the glTF file, at most `limit` bytes of it. Other schemes (http...) are
/// refused, and so is anything but a regular file: a URI naming a FIFO,
/// `/dev/zero` or a terminal would otherwise block or read without end.
/// Unless `allow_outside`, the path must stay inside `base` (see
/// [`confined`]).
pub(super) fn read_uri(base: &Path, uri: &str, limit: u64, allow_outside: bool) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (meta, data) = rest.split_once(',').ok_or("data URI has no ','")?;
        return if meta.ends_with(";base64") {
            base64_decode(data).map_err(|e| format!("data URI: {e}"))
        } else {
            percent_decode(data).ok_or_else(|| "data URI has a bad %-escape".into())
        };
    }
    let scheme_end = uri.find(':');
    if scheme_end.is_some_and(|i| i > 1 && uri[..i].chars().all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))) {
        return Err(format!("URI scheme of {uri:?} is not supported (only data: and relative paths)"));
    }
    let decoded = percent_decode(uri).ok_or_else(|| format!("URI {uri:?} has a bad %-escape"))?;
    let rel = String::from_utf8(decoded).map_err(|_| format!("URI {uri:?} is not UTF-8 after %-decoding"))?;
    let path = base.join(&rel);
    if !allow_outside {
        confined(base, Path::new(&rel), &path).map_err(|why| format!("URI {uri:?} {why}; --allow-outside-uris allows it"))?;
    }
    read_regular_file(&path, limit).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// Why `path` (`base` joined with the decoded URI `rel`) is not inside
/// `base`, if it is not. glTF defines URIs as relative to the file, and a
/// scene downloaded from anywhere must not make us read `/etc/...` or
/// `~/.ssh/...` (as an image, or worse as geometry that ends up in a
/// picture). Three ways out are closed: an absolute path; `..` climbing
/// above the folder (checked on the components, so it holds for files that
/// do not exist); and a symlink inside the folder pointing out of it
/// (checked on the canonical paths, once the file exists). Percent-decoding
/// has already happened, so `%2e%2e/` is `../` here.
fn confined(base: &Path, rel: &Path, path: &Path) -> Result<(), String> {
    use std::path::Component;
    if rel.has_root() || rel.is_absolute() {
        return Err("is an absolute path, outside the scene's folder".into());
    }
    let mut depth = 0usize;
    for c in rel.components() {
        match c {
            Component::ParentDir if depth == 0 => return Err("climbs with '..' outside the scene's folder".into()),
            Component::ParentDir => depth -= 1,
            Component::Normal(_) => depth += 1,
            Component::CurDir => {}
            Component::RootDir | Component::Prefix(_) => return Err("is an absolute path, outside the scene's folder".into()),
        }
    }
    let base = if base.as_os_str().is_empty() { Path::new(".") } else { base };
    // A missing file is refused by the read that follows, with its own message.
    if let (Ok(real_base), Ok(real)) = (base.canonicalize(), path.canonicalize()) {
        if !real.starts_with(&real_base) {
            return Err(format!("resolves to {}, outside the scene's folder {} (through a symlink)", real.display(), real_base.display()));
        }
    }
    Ok(())
}

/// Up to `limit` bytes of the regular file at `path`.
fn read_regular_file(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    use std::io::Read;
    // Check the type before opening: opening a FIFO for reading blocks.
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut data = Vec::with_capacity(usize::try_from(meta.len().min(limit)).unwrap_or(0));
    file.take(limit).read_to_end(&mut data).map_err(|e| e.to_string())?;
    Ok(data)
}

pub(super) fn percent_decode(s: &str) -> Option<Vec<u8>> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    Some(out)
}

/// Standard base64 (RFC 4648 §4), padding optional, no whitespace.
pub(super) fn base64_decode(s: &str) -> Result<Vec<u8>, String> {
    let s = s.trim_end_matches('=');
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for (i, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return Err(format!("invalid base64 character {:?} at {i}", c as char)),
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    if bits >= 6 {
        return Err("truncated base64".into());
    }
    Ok(out)
}

#[cfg(test)]
#[path = "uri_tests.rs"]
mod tests;

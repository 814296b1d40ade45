//! `fmuResourceLocation` is a `file` URI (RFC 3986, RFC 8089): `file:///abs`, `file:/abs` or
//! `file://localhost/abs`, percent-encoded, with or without a trailing slash.

use std::path::PathBuf;

/// The local folder a `file` URI names, or `None` if it is not a local `file` URI.
pub fn resource_folder(uri: &str) -> Option<PathBuf> {
    let rest = uri
        .strip_prefix("file:")
        .or_else(|| uri.strip_prefix("FILE:"))?;
    let path = if let Some(after) = rest.strip_prefix("//") {
        // An authority follows: only the empty one and "localhost" mean this machine.
        let slash = after.find('/')?;
        let (authority, path) = after.split_at(slash);
        if !(authority.is_empty() || authority.eq_ignore_ascii_case("localhost")) {
            return None;
        }
        path
    } else {
        rest
    };
    if !path.starts_with('/') {
        return None;
    }
    let decoded = percent_decode(path)?;
    Some(PathBuf::from(decoded))
}

fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3)?;
            let hex = std::str::from_utf8(hex).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_the_forms_importers_send() {
        let p = PathBuf::from("/tmp/fmu x/resources");
        assert_eq!(
            resource_folder("file:///tmp/fmu%20x/resources"),
            Some(p.clone())
        );
        assert_eq!(
            resource_folder("file:/tmp/fmu%20x/resources"),
            Some(p.clone())
        );
        assert_eq!(
            resource_folder("file://localhost/tmp/fmu%20x/resources"),
            Some(p)
        );
        assert_eq!(
            resource_folder("file:///tmp/r/"),
            Some(PathBuf::from("/tmp/r/"))
        );
    }

    #[test]
    fn refuses_what_is_not_a_local_file_uri() {
        assert_eq!(resource_folder("http://example.org/x"), None);
        assert_eq!(resource_folder("file://otherhost/x"), None);
        assert_eq!(resource_folder("file:relative"), None);
        assert_eq!(resource_folder("file:///bad%2"), None);
        assert_eq!(resource_folder("file:///bad%zz"), None);
        assert_eq!(resource_folder(""), None);
    }
}

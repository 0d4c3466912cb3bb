//! Messages whose bytes are not valid UTF-8: the JSON cannot hold them, so they
//! would be dropped, and an edit lost (later incremental edits would then apply
//! to stale text). Instead each invalid sequence becomes U+FFFD, the message goes
//! on, and the count tells the server to say so to the user.

use std::sync::atomic::{AtomicUsize, Ordering};

/// Messages repaired since the server last asked.
static REPAIRED: AtomicUsize = AtomicUsize::new(0);

/// `body` with every invalid UTF-8 sequence replaced by U+FFFD (counted).
pub fn valid_utf8(body: Vec<u8>) -> Vec<u8> {
    match String::from_utf8(body) {
        Ok(s) => s.into_bytes(),
        Err(e) => {
            REPAIRED.fetch_add(1, Ordering::SeqCst);
            String::from_utf8_lossy(e.as_bytes())
                .into_owned()
                .into_bytes()
        }
    }
}

/// How many messages were repaired since the last call.
pub fn take_repaired() -> usize {
    REPAIRED.swap(0, Ordering::SeqCst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_bytes_become_replacement_characters() {
        let before = take_repaired();
        let _ = before;
        assert_eq!(valid_utf8(b"ok \xc3\xa9".to_vec()), "ok é".as_bytes());
        assert_eq!(take_repaired(), 0);
        assert_eq!(
            valid_utf8(b"a\xffb\xc3".to_vec()),
            "a\u{FFFD}b\u{FFFD}".as_bytes()
        );
        assert_eq!(take_repaired(), 1);
    }
}

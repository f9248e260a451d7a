//! Tests of URI resolution: data URIs, regular files only, and the
//! confinement to the scene's folder.
use super::*;

#[test]
fn base64_round_trips_and_refuses_junk() {
    assert_eq!(base64_decode("aGVsbG8=").unwrap(), b"hello");
    assert_eq!(base64_decode("aGVsbG8").unwrap(), b"hello");
    assert_eq!(base64_decode("AAECAw==").unwrap(), [0, 1, 2, 3]);
    assert!(base64_decode("aGV*bG8=").is_err());
    assert!(base64_decode("a").is_err());
}

#[test]
fn uris_read_regular_files_only_and_at_most_the_limit() {
    let dir = std::env::temp_dir().join(format!("refllab-uri-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("b.bin"), [1u8, 2, 3, 4, 5, 6]).unwrap();
    assert_eq!(read_uri(&dir, "b.bin", 4, false).unwrap(), [1, 2, 3, 4]);
    assert_eq!(read_uri(&dir, "b.bin", 100, false).unwrap().len(), 6);
    assert!(read_uri(&dir, ".", 100, false).unwrap_err().contains("not a regular file"));
    #[cfg(unix)]
    {
        // Neither endless nor blocking.
        assert!(read_uri(&dir, "/dev/zero", 100, true).unwrap_err().contains("not a regular file"));
        let fifo = dir.join("fifo");
        let _ = std::fs::remove_file(&fifo);
        if std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success()) {
            assert!(read_uri(&dir, "fifo", 100, false).unwrap_err().contains("not a regular file"));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn percent_decoding() {
    assert_eq!(percent_decode("a%20b").unwrap(), b"a b");
    assert!(percent_decode("a%2").is_none());
    assert!(percent_decode("a%zz").is_none());
    assert!(percent_decode("%C3%").is_none());
}

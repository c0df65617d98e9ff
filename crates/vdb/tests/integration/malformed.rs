//! Malformed input: missing, truncated and corrupted files are errors naming the file,
//! never panics; valid files outside the supported subset are `Unsupported`.

use std::path::PathBuf;
use voltrace_vdb::{VdbError, VdbFile};

fn dragon_bytes() -> Option<Vec<u8>> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/vdb/dragon.vdb");
    match std::fs::read(&p) {
        Ok(b) => Some(b),
        Err(_) => {
            eprintln!("note: {} is absent, skipping", p.display());
            None
        }
    }
}

fn fixture_bytes() -> Vec<u8> {
    std::fs::read(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/fixtures.vdb"))
        .unwrap()
}

/// Parses `bytes` and reads every grid; the first error, if any.
fn parse(bytes: Vec<u8>) -> Result<(), VdbError> {
    let f = VdbFile::from_bytes(bytes, "bad.vdb")?;
    for g in f.grids.clone() {
        f.read_grid(&g.unique_name)?;
    }
    Ok(())
}

/// Where the three i64 offsets of the descriptor of the grid of type `ty` lie.
fn offsets_at(bytes: &[u8], ty: &[u8]) -> usize {
    let i = bytes.windows(ty.len()).position(|w| w == ty).unwrap() + ty.len();
    let parent = u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
    i + 4 + parent
}

fn read_i64(b: &[u8], at: usize) -> i64 {
    i64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

#[test]
fn missing_and_foreign_files() {
    let e = VdbFile::open("/nonexistent/cloud.vdb").unwrap_err();
    assert!(
        matches!(e, VdbError::Io { .. }) && e.to_string().contains("/nonexistent/cloud.vdb"),
        "{e}"
    );
    let e = parse(b"\x93NUMPY\x01\x00 not a vdb at all".to_vec()).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("bad.vdb: corrupt at byte 0: not an OpenVDB file"),
        "{e}"
    );
    let e = parse(Vec::new()).unwrap_err();
    assert!(matches!(e, VdbError::Truncated { .. }), "{e}");
    assert!(
        e.to_string().contains("bad.vdb") && e.to_string().contains("magic"),
        "{e}"
    );
}

#[test]
fn every_truncated_prefix_is_an_error() {
    for bytes in dragon_bytes().into_iter().chain([fixture_bytes()]) {
        for cut in (0..bytes.len()).step_by(if bytes.len() > 100_000 { 7 } else { 3 }) {
            let e = parse(bytes[..cut].to_vec());
            assert!(e.is_err(), "a prefix of {cut} bytes parsed");
            assert!(e.unwrap_err().to_string().starts_with("bad.vdb: "));
        }
    }
}

#[test]
fn trees_truncated_behind_valid_offsets_are_errors() {
    // Cut the file inside the topology or the leaf buffers, and shorten the grid's
    // recorded end (and block start) to match, so the reader gets into the tree.
    let Some(bytes) = dragon_bytes() else { return };
    let at = offsets_at(&bytes, b"Tree_float_5_4_3");
    let (grid_pos, block_pos) = (
        read_i64(&bytes, at) as usize,
        read_i64(&bytes, at + 8) as usize,
    );
    let mut kinds = std::collections::BTreeSet::new();
    for cut in (grid_pos..bytes.len()).step_by(7) {
        let mut b = bytes[..cut].to_vec();
        b[at + 8..at + 16].copy_from_slice(&(block_pos.min(cut) as i64).to_le_bytes());
        b[at + 16..at + 24].copy_from_slice(&(cut as i64).to_le_bytes());
        match parse(b) {
            Ok(()) => panic!("cut at {cut} parsed"),
            Err(e) => {
                assert!(e.to_string().starts_with("bad.vdb: "), "{e}");
                kinds.insert(match e {
                    VdbError::Truncated { .. } => "truncated",
                    VdbError::Corrupt { .. } => "corrupt",
                    _ => "other",
                });
            }
        }
    }
    assert!(kinds.contains("truncated"), "{kinds:?}");
}

#[test]
fn random_corruption_never_panics() {
    let mut inputs = vec![fixture_bytes()];
    inputs.extend(dragon_bytes());
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) as usize
    };
    let (mut ok, mut err) = (0, 0);
    for bytes in &inputs {
        for round in 0..1000 {
            let mut b = bytes.clone();
            match round % 3 {
                // A few flipped bits anywhere
                0 => {
                    for _ in 0..1 + next() % 4 {
                        let i = next() % b.len();
                        b[i] ^= 1 << (next() % 8);
                    }
                }
                // A run of 0xff (huge sizes, counts, offsets)
                1 => {
                    let i = next() % (b.len() - 8);
                    b[i..i + 8].fill(0xff);
                }
                // A random byte in the first 4 KiB (header, descriptors, topology)
                _ => {
                    let i = next() % 4096.min(b.len());
                    b[i] = next() as u8;
                }
            }
            match parse(b) {
                Ok(()) => ok += 1,
                Err(e) => {
                    assert!(e.to_string().starts_with("bad.vdb: "), "{e}");
                    err += 1;
                }
            }
        }
    }
    eprintln!("corrupted inputs: {ok} parsed, {err} errors");
    assert!(err > 0);
}

#[test]
fn unsupported_versions_types_maps_and_codecs() {
    let Some(bytes) = dragon_bytes() else { return };
    let patch = |at: usize, with: &[u8]| {
        let mut b = bytes.clone();
        b[at..at + with.len()].copy_from_slice(with);
        b
    };
    let find = |s: &[u8]| bytes.windows(s.len()).position(|w| w == s).unwrap();
    let unsupported = |b: Vec<u8>, needle: &str| match parse(b) {
        Err(e @ VdbError::Unsupported { .. }) => {
            let m = e.to_string();
            assert!(
                m.starts_with("bad.vdb: unsupported: ") && m.contains(needle),
                "{m}"
            );
        }
        other => panic!("expected unsupported {needle}, got {other:?}"),
    };
    unsupported(patch(8, &221u32.to_le_bytes()), "version 221");
    unsupported(patch(8, &225u32.to_le_bytes()), "version 225");
    unsupported(
        patch(find(b"Tree_float_5_4_3"), b"Tree_int32_5_4_3"),
        "Tree_int32_5_4_3",
    );
    unsupported(
        patch(find(b"UniformScaleMap"), b"UniformScaleMaq"),
        "UniformScaleMaq",
    );

    // The first LZ4 leaf chunk, relabelled as Zstd. Leaves: 64-byte mask, metadata 0,
    // an i64 size, the Blosc frame (flags in its third byte).
    let at = offsets_at(&bytes, b"Tree_float_5_4_3");
    let mut p = read_i64(&bytes, at + 8) as usize;
    let flags_at = loop {
        assert_eq!(bytes[p + 64], 0);
        let n = read_i64(&bytes, p + 65) as usize;
        if bytes[p + 73 + 2] == 0x21 {
            break p + 73 + 2;
        }
        p += 73 + n;
    };
    unsupported(patch(flags_at, &[0x81]), "Zstd");
    unsupported(patch(flags_at, &[0x01]), "BloscLZ");
    let e = parse(patch(flags_at, &[0xe1])).unwrap_err();
    assert!(
        matches!(e, VdbError::Corrupt { .. }) && e.to_string().contains("unknown Blosc codec 7"),
        "{e}"
    );
}

/// The fuzz corpus of the `vdb_read` target (fuzz/corpus/vdb_read) replayed on stable:
/// every file parses or fails cleanly, through the fuzz target's own entry point.
#[path = "../../../../fuzz/src/vdb.rs"]
mod fuzz_vdb;

#[test]
fn fuzz_corpus_replays_without_panics() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/vdb_read");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let bytes = std::fs::read(entry.unwrap().path()).unwrap();
        let _ = fuzz_vdb::vdb_read(&bytes);
        n += 1;
    }
    assert!(n > 0, "no corpus in {}", dir.display());
}

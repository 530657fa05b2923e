//! Checkpoints altered on purpose, with their length and CRC-32
//! recomputed so the checksum cannot catch them: seeded mutations (runs
//! of 0xff, random bytes, truncations, spliced copies, huge length
//! prefixes) of a real run's checkpoint. Each must be refused with a
//! message or, if it still decodes into a consistent state, step without
//! a panic. `cargo test --release --test suite -- --ignored hostile` runs
//! 20 times more cases.

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rodflow::io::checkpoint::{crc32, decode_checked, CheckpointError};
use rodflow::runner::state::RunState;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_rodflow");

/// A valid checkpoint of a short 100-grain run.
fn checkpoint() -> Vec<u8> {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let o = Command::new(BIN)
        .args(["run", "--quiet", "--out", dir.to_str().unwrap()])
        .args(["--set", "particles.count=100", "--set", "run.strain=0.1"])
        .args(["--set", "trajectory.enabled=false"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, path) = rodflow::io::checkpoint::list(&dir)
        .into_iter()
        .next()
        .unwrap();
    std::fs::read(path).unwrap()
}

/// Header and payload of a checkpoint file.
fn split(bytes: &[u8]) -> (Vec<u8>, Vec<u8>) {
    let strlen = u16::from_le_bytes([bytes[40], bytes[41]]) as usize;
    let start = 42 + strlen;
    (bytes[..start].to_vec(), bytes[start..].to_vec())
}

/// The file with `payload`, its length and CRC rewritten.
fn join(header: &[u8], payload: &[u8]) -> Vec<u8> {
    let mut h = header.to_vec();
    h[28..36].copy_from_slice(&(payload.len() as u64).to_le_bytes());
    h[36..40].copy_from_slice(&crc32(payload).to_le_bytes());
    h.extend_from_slice(payload);
    h
}

fn mutate(payload: &[u8], rng: &mut Xoshiro256PlusPlus) -> Vec<u8> {
    let mut p = payload.to_vec();
    let n = p.len();
    match rng.random_range(0..5) {
        0 => {
            // A run of 0xff.
            let at = rng.random_range(0..n);
            let len = rng.random_range(1..64).min(n - at);
            p[at..at + len].fill(0xff);
        }
        1 => {
            // Random bytes here and there.
            for _ in 0..rng.random_range(1..8) {
                let at = rng.random_range(0..n);
                p[at] = rng.random();
            }
        }
        2 => p.truncate(rng.random_range(0..n)),
        3 => {
            // A copy of one stretch spliced over another.
            let (a, b) = (rng.random_range(0..n), rng.random_range(0..n));
            let len = rng.random_range(1..256).min(n - a).min(n - b);
            let chunk = p[a..a + len].to_vec();
            p[b..b + len].copy_from_slice(&chunk);
        }
        _ => {
            // A huge length prefix (postcard varint) somewhere.
            let at = rng.random_range(0..n.saturating_sub(10));
            p[at..at + 10]
                .copy_from_slice(&[0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x01]);
        }
    }
    p
}

fn run_cases(cases: usize, seed: u64) -> (usize, usize, usize) {
    let original = checkpoint();
    let (header, payload) = split(&original);
    // The unaltered file reads.
    decode_checked::<RunState>(&join(&header, &payload)).expect("the original is consistent");
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let (mut refused, mut inconsistent, mut stepped) = (0, 0, 0);
    for case in 0..cases {
        let bytes = join(&header, &mutate(&payload, &mut rng));
        let result = std::panic::catch_unwind(|| match decode_checked::<RunState>(&bytes) {
            Err(CheckpointError::Inconsistent(why)) => {
                assert!(!why.is_empty());
                1
            }
            Err(e) => {
                assert!(!e.to_string().is_empty());
                0
            }
            Ok((_, mut state)) => {
                // Consistent: it must step (or stop with an error), not panic.
                for _ in 0..20 {
                    if state.sim.step().is_err() {
                        break;
                    }
                }
                let _ = state.sampler.row(&state.sim, &state.config);
                2
            }
        });
        match result {
            Ok(0) => refused += 1,
            Ok(1) => inconsistent += 1,
            Ok(_) => stepped += 1,
            Err(_) => panic!("case {case} (seed {seed}) panicked"),
        }
    }
    (refused, inconsistent, stepped)
}

#[test]
fn altered_checkpoints_are_refused_or_run_but_never_panic() {
    let (refused, inconsistent, stepped) = run_cases(2000, 1);
    eprintln!("2000 altered checkpoints: {refused} undecodable, {inconsistent} inconsistent, {stepped} consistent and stepped");
    assert_eq!(refused + inconsistent + stepped, 2000);
    assert!(
        refused > 0 && inconsistent > 0,
        "the mutations must reach both checks"
    );
}

#[test]
#[ignore = "long: 40000 cases"]
fn many_altered_checkpoints() {
    for seed in 2..22 {
        run_cases(2000, seed);
    }
}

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

/// `text` with a seeded mutation: bytes replaced, cut, spliced, a huge
/// number or a stray quote or bracket put in.
fn mutate_text(text: &str, rng: &mut Xoshiro256PlusPlus) -> String {
    let mut b = text.as_bytes().to_vec();
    let n = b.len();
    let at = rng.random_range(0..n);
    match rng.random_range(0..6) {
        0 => b[at] = rng.random(),
        1 => b.truncate(at),
        2 => {
            let from = rng.random_range(0..n);
            let len = rng.random_range(1..64).min(n - from).min(n - at);
            let chunk = b[from..from + len].to_vec();
            b[at..at + len].copy_from_slice(&chunk);
        }
        3 => b
            .splice(at..at, b"99999999999999999999999".iter().copied())
            .for_each(drop),
        4 => b.splice(at..at, b"\"[{=".iter().copied()).for_each(drop),
        _ => b.splice(at..at, b"1e308".iter().copied()).for_each(drop),
    }
    String::from_utf8_lossy(&b).into_owned()
}

/// Altered configuration files, sweep files and `runs.csv`: each read
/// either fails with a message or gives a value, never a panic.
#[test]
fn altered_text_inputs_never_panic() {
    let config = Command::new(BIN).arg("config").output().unwrap();
    let config = String::from_utf8(config.stdout).unwrap();
    let sweep = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/small-sweep.toml"),
    )
    .unwrap();
    let runs_csv = "run,status,particles.aspect_ratio,contact.friction,shear.inertial_number,mu,mu_err,phi,phi_err\n\
                    a,done,2,0.1,0.01,0.4,0.01,0.6,0.001\n\
                    b,done,2,0.1,0.03,0.45,0.01,0.59,0.001\n\
                    c,done,2,0.1,0.1,0.5,0.02,0.58,0.002\n\
                    d,failed,2,0.1,0.3,,,,\n";
    let tmp = tempfile::tempdir().unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let mut refused = [0usize; 3];
    for case in 0..3000 {
        let kind = case % 3;
        let text = mutate_text([config.as_str(), sweep.as_str(), runs_csv][kind], &mut rng);
        let ok = std::panic::catch_unwind(|| match kind {
            0 => rodflow::config::overrides::resolve(&text, &[]).is_ok(),
            1 => rodflow::sweep::SweepSpec::parse(&text, "altered.toml", tmp.path())
                .and_then(|s| s.plan())
                .is_ok(),
            _ => {
                let dir = tmp.path().join(format!("s{case}"));
                std::fs::create_dir_all(&dir).unwrap();
                std::fs::write(dir.join("runs.csv"), &text).unwrap();
                let options = rodflow::analysis::FitOptions {
                    i_max: 1.0,
                    ..Default::default()
                };
                let fitted = rodflow::analysis::fit_sweep(&dir, &options).is_ok();
                let plotted = rodflow::plot::plot_sweep(&dir, &options).is_ok();
                fitted && plotted
            }
        })
        .unwrap_or_else(|_| panic!("case {case} panicked on:\n{text}"));
        refused[kind] += !ok as usize;
    }
    eprintln!("1000 each of altered config, sweep and runs.csv files: {refused:?} refused");
    assert!(refused.iter().all(|&r| r > 0), "{refused:?}");
}

/// Altered trajectory files: the reader refuses or reads, never panics.
#[test]
fn altered_gsd_files_never_panic() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let o = Command::new(BIN)
        .args(["run", "--quiet", "--out", dir.to_str().unwrap()])
        .args(["--set", "particles.count=100", "--set", "run.strain=0.2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let original = std::fs::read(dir.join("trajectory.gsd")).unwrap();
    let path = tmp.path().join("altered.gsd");
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut refused = 0;
    for case in 0..1000 {
        let mut b = original.clone();
        let n = b.len();
        match case % 3 {
            0 => {
                for _ in 0..rng.random_range(1..16) {
                    // Mostly in the header and index, where the numbers are.
                    let at = if rng.random_range(0..2) == 0 {
                        rng.random_range(0..256)
                    } else {
                        rng.random_range(0..n)
                    };
                    b[at] = rng.random();
                }
            }
            1 => b.truncate(rng.random_range(0..n)),
            _ => {
                let at = rng.random_range(0..5) * 8;
                b[at..at + 8].copy_from_slice(&u64::MAX.to_le_bytes());
            }
        }
        std::fs::write(&path, &b).unwrap();
        let result = std::panic::catch_unwind(|| match rodflow::io::gsd::GsdFile::open(&path) {
            Ok(f) => {
                for frame in 0..f.frames.min(3) {
                    let _ = f.f32s(frame, "particles/position");
                }
                true
            }
            Err(_) => false,
        });
        refused += !result.unwrap_or_else(|_| panic!("case {case} panicked")) as usize;
    }
    assert!(refused > 0);
}

//! Timing only (issue 10's 15-minute budget): writes synthetic stand-ins of MSR Action3D and
//! UTKinect-Action3D at the real sets' sizes, in their file formats, under `OUT` (never under
//! SOM_DATASETS), so that `bench-eval run msr-action3d` and `run utkinect` can be timed on a copy that
//! lacks them. Their accuracies mean nothing: the synthetic generator has 8 actions and 5 named mistakes,
//! so several of MSR's 20 action ids share one motion (with different random streams).
//!
//! MSR Action3D: 20 actions x 10 subjects x 3 takes at 15 Hz (about 40 frames a clip; the real set has
//! 567 clips). UTKinect: 10 subjects x 2 takes, each take one joints file holding the 10 actions one
//! after another, frame ids counting a 30 Hz video with every second id present.
//!
//! `OUT=/tmp/copies cargo run --release -p bench-eval --example timing_copies`

use std::fmt::Write as _;
use std::path::PathBuf;

use features::synth::{generate_sequence, Action, Mistake, SynthConfig};

fn variants() -> Vec<(Action, Option<Mistake>)> {
    let mut v = Vec::new();
    for a in Action::ALL {
        v.push((a, None));
        for &m in a.mistakes() {
            v.push((a, Some(m)));
        }
    }
    v
}

/// Clips at 15 Hz with 1 cm of sensor noise, in `layout`.
fn clips(layout: features::Layout, seed: u64) -> SynthConfig {
    SynthConfig {
        layout,
        frame_rate: 15.0,
        seed,
        noise_std: 0.01,
        dropout: 0.0,
        ..SynthConfig::default()
    }
}

fn main() -> anyhow::Result<()> {
    let out = PathBuf::from(std::env::var("OUT").unwrap_or_else(|_| "/tmp/copies".into()));
    let variants = variants();
    let msr = out.join("msr-action3d");
    std::fs::create_dir_all(&msr)?;
    for id in 1..=20usize {
        let (action, mistake) = variants[(id - 1) % variants.len()];
        let config = clips(features::Layout::MsrAction3d, 1000 + id as u64);
        for subject in 0..10 {
            for take in 0..3 {
                let s = generate_sequence(&config, subject, action, mistake, take)?;
                let p = s.skeleton.positions();
                let mut text = String::new();
                for t in 0..p.shape()[0] {
                    for j in 0..p.shape()[1] {
                        let (x, y, z) = (p[[t, j, 0]], p[[t, j, 1]], p[[t, j, 2]]);
                        writeln!(text, "{x:.5} {y:.5} {z:.5} 1")?;
                    }
                }
                let name = format!(
                    "a{id:02}_s{:02}_e{:02}_skeleton3D.txt",
                    subject + 1,
                    take + 1
                );
                std::fs::write(msr.join(name), text)?;
            }
        }
    }
    let utk = out.join("utkinect");
    std::fs::create_dir_all(utk.join("joints"))?;
    let names = datasets::utkinect::ACTIONS;
    let mut labels = String::new();
    for subject in 0..10 {
        for take in 0..2 {
            let mut joints = String::new();
            let mut frame_id = 100u64;
            writeln!(labels, "s{:02}_e{:02}", subject + 1, take + 1)?;
            for (i, name) in names.iter().enumerate() {
                let (action, mistake) = variants[i % variants.len()];
                let config = clips(features::Layout::KinectV1, 2000 + i as u64);
                let s = generate_sequence(&config, subject, action, mistake, take)?;
                let p = s.skeleton.positions();
                let start = frame_id;
                for t in 0..p.shape()[0] {
                    write!(joints, "{frame_id}")?;
                    for j in 0..p.shape()[1] {
                        write!(
                            joints,
                            " {:.5} {:.5} {:.5}",
                            p[[t, j, 0]],
                            p[[t, j, 1]],
                            p[[t, j, 2]]
                        )?;
                    }
                    joints.push('\n');
                    frame_id += 2;
                }
                writeln!(labels, "{name}: {start} {}", frame_id - 2)?;
                frame_id += 20;
            }
            std::fs::write(
                utk.join("joints")
                    .join(format!("joints_s{:02}_e{:02}.txt", subject + 1, take + 1)),
                joints,
            )?;
        }
    }
    std::fs::write(utk.join("actionLabel.txt"), labels)?;
    println!("wrote {}", out.display());
    Ok(())
}

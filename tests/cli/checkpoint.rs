//! `paradyn batch` checkpoints (issue 8 item 14): a Monte Carlo killed mid-study (SIGKILL,
//! a real process) continues from its stored chunks with `--resume` and ends with exactly
//! the files of an uninterrupted run.
use std::fs;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::*;

fn mc_batch(dir: &Path, samples: usize) -> String {
    batch_file(
        dir,
        "batch.json",
        &format!(
            r#"
  "limits": {{"max_impact_velocity": "7 m/s", "max_opening_load": {{"drag": "45 kN"}}}},
  "studies": [
    {{"name": "mc", "kind": "monte-carlo", "samples": {samples}, "seed": 3,
      "dispersions": [{{"path": "store.mass", "distribution": "normal", "sd": "1 %"}},
                      {{"path": "parachutes.drag.cd", "distribution": "normal", "sd": "5 %"}},
                      {{"path": "release.velocity", "distribution": "uniform", "half_width": "2 m/s"}}]}}
  ]
"#
        ),
    )
}

/// The result files to compare: summary.json and every CSV, by name.
fn results(out: &Path) -> Vec<(String, String)> {
    let mut v = vec![(
        "summary.json".to_string(),
        fs::read_to_string(out.join("summary.json")).unwrap(),
    )];
    for e in fs::read_dir(out.join("data")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "csv") {
            v.push((
                p.file_name().unwrap().to_string_lossy().into_owned(),
                fs::read_to_string(&p).unwrap(),
            ));
        }
    }
    v.sort();
    v
}

fn chunk_files(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with("samples-") && n.ends_with(".bin"))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn a_monte_carlo_killed_mid_study_resumes_to_identical_files() {
    let dir = scratch("batch-kill");
    let b = mc_batch(&dir, 12_000);
    let whole = dir.join("whole");
    paradyn(&["batch", &b, "--out", whole.to_str().unwrap(), "--jobs", "1"]).ok();
    // Finished: the study is stored and its checkpoints are gone.
    assert!(whole.join("studies/mc.json").is_file());
    assert!(!whole.join("studies/mc.chunks").exists());

    let out = dir.join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_paradyn"))
        .args(["batch", &b, "--out", out.to_str().unwrap(), "--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let chunks = out.join("studies/mc.chunks");
    let t0 = Instant::now();
    while chunk_files(&chunks).len() < 2 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run finished before it could be killed; make the study longer"
        );
        assert!(t0.elapsed() < Duration::from_secs(300), "no checkpoint appeared");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let kept = chunk_files(&chunks);
    assert!(!kept.is_empty() && kept.len() < 12, "{kept:?}");
    assert!(
        !out.join("studies/mc.json").exists(),
        "killed before the study finished"
    );

    let r = paradyn(&[
        "batch",
        &b,
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "1",
        "--resume",
    ])
    .ok();
    assert!(r.stdout.contains("mc"), "{}", r.stdout);
    assert_eq!(results(&out), results(&whole));
    assert!(!chunks.exists(), "checkpoints removed once the study is stored");
}

#[test]
fn a_checkpoint_of_another_study_spec_is_not_reused() {
    let dir = scratch("batch-foreign-chunk");
    let b = mc_batch(&dir, 2_500);
    let whole = dir.join("whole");
    paradyn(&["batch", &b, "--out", whole.to_str().unwrap()]).ok();
    // Catch a chunk of the same study with another seed (same name, same chunk keys).
    let other = dir.join("other");
    fs::create_dir_all(&other).unwrap();
    let b4 = write(
        &other,
        "batch.json",
        &fs::read_to_string(&b)
            .unwrap()
            .replace("\"seed\": 3", "\"seed\": 4"),
    );
    let o4 = other.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_paradyn"))
        .args(["batch", &b4, "--out", o4.to_str().unwrap(), "--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let src = o4.join("studies/mc.chunks");
    let key = "samples-0000000000-0000001000.bin";
    let t0 = Instant::now();
    let foreign = loop {
        if let Ok(t) = fs::read(src.join(key)) {
            break t;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the seed-4 run ended before a chunk was caught"
        );
        assert!(t0.elapsed() < Duration::from_secs(300));
        std::thread::sleep(Duration::from_millis(1));
    };
    child.kill().unwrap();
    child.wait().unwrap();
    // A run of the seed-3 batch "killed" with that chunk in its checkpoint location.
    let out = dir.join("out");
    paradyn(&["batch", &b, "--out", out.to_str().unwrap()]).ok();
    fs::remove_file(out.join("studies/mc.json")).unwrap();
    fs::create_dir_all(out.join("studies/mc.chunks")).unwrap();
    fs::write(out.join("studies/mc.chunks").join(key), &foreign).unwrap();
    paradyn(&["batch", &b, "--out", out.to_str().unwrap(), "--resume"]).ok();
    assert_eq!(results(&out), results(&whole));
}

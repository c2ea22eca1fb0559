//! `paradyn batch` tests: small batches of the standard case (debug builds stay fast).
use std::fs;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::*;
use crate::files::staging_files;

/// A small batch of the standard case with every study kind.
fn small_batch(dir: &Path, samples: usize, extra_dispersion: &str) -> String {
    batch_file(
        dir,
        "batch.json",
        &format!(
            r#"
  "limits": {{"max_impact_velocity": "7 m/s", "max_opening_load": {{"drag": "45 kN"}}, "altitude_range": "100 m..1500 m"}},
  "studies": [
    {{"name": "flight", "kind": "flight"}},
    {{"name": "alt", "kind": "sweep", "paths": [{{"path": "release.altitude", "values": ["300 m", "457.2 m", "900 m"]}}]}},
    {{"name": "minalt", "kind": "min-altitude", "tolerance": "1 cm"}},
    {{"name": "mc", "kind": "monte-carlo", "samples": {samples}, "seed": 42,
      "dispersions": [{{"path": "store.mass", "distribution": "normal", "sd": "1 %"}},
                      {{"path": "parachutes.drag.filling.c", "distribution": "triangular", "half_width": "10 %"}},
                      {{"path": "sequence.timer1.trigger.time", "distribution": "uniform", "half_width": "20 ms"}}{extra_dispersion}],
      "min_height": {{"probability": 0.9, "from": "200 m", "to": "1500 m"}}}}
  ]
"#
        ),
    )
}

#[test]
fn batch_writes_every_output_and_agrees_with_simulate_and_design() {
    let dir = scratch("batch-all");
    let b = small_batch(&dir, 20, "");
    let out = dir.join("out");
    let r = paradyn(&["batch", &b, "--out", out.to_str().unwrap()]).ok();
    assert!(r.stdout.contains("report:"), "{}", r.stdout);
    for f in [
        "report.html",
        "report.md",
        "summary.json",
        "inputs/batch.json",
        "inputs/scenario.json",
        "inputs/manifest.json",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let s = batch_summary(&out);
    assert_eq!(s["version"], env!("CARGO_PKG_VERSION"));
    // Every SVG parses as XML; every table is a CSV with a header.
    let figs: Vec<_> = fs::read_dir(out.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(figs.len() >= 10, "{figs:?}");
    for f in &figs {
        let text = read(f);
        let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert_eq!(doc.root_element().tag_name().name(), "svg");
    }
    let csvs: Vec<_> = fs::read_dir(out.join("data"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(csvs.iter().any(|p| p.ends_with("alt-points.csv")));
    for c in &csvs {
        assert!(
            read(c).lines().next().is_some_and(|h| h.contains(',')),
            "{}",
            c.display()
        );
    }
    // The HTML is self-contained: inline SVG, no external resources.
    let html = read(&out.join("report.html"));
    assert!(html.contains("<svg") && !html.contains("http://cdn") && !html.contains("src=\"http"));
    // Numbers agree with `simulate`.
    let sim = paradyn(&["simulate", "configs/sirac.json", "--format", "json"])
        .ok()
        .json();
    let fl = &study(&s, "flight")["summary"]["flight"];
    assert_eq!(fl["impact"]["velocity"], sim["impact"]["velocity"]);
    assert_eq!(fl["impact"]["time"], sim["impact"]["time"]);
    assert_eq!(
        fl["parachutes"][1]["peak_load"],
        sim["parachutes"][1]["peak_load"]
    );
    let sim900 = paradyn(&[
        "simulate",
        "configs/sirac.json",
        "--altitude",
        "900 m",
        "--format",
        "json",
    ])
    .ok()
    .json();
    let pts = read(&out.join("data/alt-points.csv"));
    let row900 = pts.lines().find(|l| l.starts_with("900,")).unwrap();
    let v: f64 = row900.split(',').nth(2).unwrap().parse().unwrap();
    assert_eq!(v, sim900["impact"]["velocity"].as_f64().unwrap());
    // The designer study agrees with the designer called directly (the MC's nominal height too).
    let h = study(&s, "minalt")["summary"]["min_altitude_m"].as_f64().unwrap();
    assert!((350.0..450.0).contains(&h), "{h}");
    let design = paradyn(&[
        "design",
        "configs/sirac.json",
        "--min-altitude",
        "--max-impact-velocity",
        "7 m/s",
        "--max-opening-load",
        "drag=45 kN",
        "--format",
        "json",
    ]);
    assert_eq!(design.code, 0, "design: {}", design.stderr);
    let d = design
        .json()
        .pointer("/min_altitude")
        .and_then(|v| v.as_f64())
        .unwrap_or_else(|| panic!("design printed no min_altitude: {}", design.stdout));
    assert!((d - h).abs() < 0.05, "design {d} vs batch {h}");
    let mh = &study(&s, "mc")["summary"]["min_height"];
    assert!((mh["nominal_m"].as_f64().unwrap() - h).abs() < 0.6, "{mh}");
}

#[test]
fn results_do_not_depend_on_jobs() {
    let dir = scratch("batch-jobs");
    let b = small_batch(&dir, 16, "");
    let (o1, o2) = (dir.join("j1"), dir.join("j2"));
    paradyn(&["batch", &b, "--out", o1.to_str().unwrap(), "--jobs", "1"]).ok();
    paradyn(&["batch", &b, "--out", o2.to_str().unwrap(), "--jobs", "2"]).ok();
    for f in [
        "summary.json",
        "data/mc-samples.csv",
        "data/mc-percentiles.csv",
        "figures/mc-landing.svg",
    ] {
        assert_eq!(
            read(&o1.join(f)),
            read(&o2.join(f)),
            "{f} differs between --jobs 1 and 2"
        );
    }
}

#[test]
fn a_failing_sample_does_not_stop_the_batch_unless_strict() {
    let dir = scratch("batch-fail");
    // A pilot-chute mass sd of 300 % makes many masses negative: the model rejects those samples.
    let b = small_batch(
        &dir,
        12,
        r#", {"path": "parachutes.pilot.mass", "distribution": "normal", "sd": "300 %"}"#,
    );
    let out = dir.join("out");
    let r = paradyn(&["batch", &b, "--out", out.to_str().unwrap()]).ok();
    assert!(r.stdout.contains("items failed"), "{}", r.stdout);
    let s = batch_summary(&out);
    let mc = study(&s, "mc");
    assert_eq!(mc["status"], "ok");
    let failed = mc["failed_items"].as_u64().unwrap();
    assert!(failed > 0 && failed < 12, "{failed}");
    assert!(read(&out.join("data/mc-samples.csv")).contains("failed"));
    let strict = paradyn(&[
        "batch",
        &b,
        "--out",
        dir.join("strict").to_str().unwrap(),
        "--strict",
    ]);
    assert_eq!(strict.code, 1, "{}", strict.stderr);
    assert!(dir.join("strict/report.html").is_file());
}

#[test]
fn resume_reuses_finished_studies() {
    let dir = scratch("batch-resume");
    let b = small_batch(&dir, 8, "");
    let out = dir.join("out");
    paradyn(&["batch", &b, "--out", out.to_str().unwrap()]).ok();
    let first = read(&out.join("studies/mc.json"));
    let samples = read(&out.join("data/mc-samples.csv"));
    // Without --resume a non-empty directory is refused.
    let again = paradyn(&["batch", &b, "--out", out.to_str().unwrap()]);
    assert_eq!(again.code, 2, "{}", again.stderr);
    assert!(again.stderr.contains("--resume"));
    // Simulate an interrupted run: one study missing, the report gone.
    fs::remove_file(out.join("studies/alt.json")).unwrap();
    fs::remove_file(out.join("report.html")).unwrap();
    let r = paradyn(&["batch", &b, "--out", out.to_str().unwrap(), "--resume"]).ok();
    assert!(r.stdout.contains("(reused)"), "{}", r.stdout);
    let alt_line = r.stdout.lines().find(|l| l.starts_with("alt")).unwrap();
    assert!(!alt_line.contains("reused"), "{alt_line}");
    assert_eq!(read(&out.join("studies/mc.json")), first);
    assert!(out.join("studies/alt.json").is_file() && out.join("report.html").is_file());
    assert_eq!(read(&out.join("data/mc-samples.csv")), samples);
    // A stored study whose streamed samples table is gone is run again.
    fs::remove_file(out.join("studies/mc-samples.csv")).unwrap();
    let r = paradyn(&["batch", &b, "--out", out.to_str().unwrap(), "--resume"]).ok();
    assert!(
        r.stderr.contains("mc-samples.csv is missing; running it again"),
        "{}",
        r.stderr
    );
    let mc_line = r.stdout.lines().find(|l| l.starts_with("mc ")).unwrap();
    assert!(!mc_line.contains("reused"), "{mc_line}");
    assert_eq!(read(&out.join("data/mc-samples.csv")), samples);
    // No temporary files are left behind.
    for dir in ["studies", "data"] {
        for e in fs::read_dir(out.join(dir)).unwrap() {
            let n = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!n.contains(".tmp-"), "{n}");
        }
    }
}

#[test]
fn invalid_batch_files_exit_2_naming_file_and_field() {
    let dir = scratch("batch-invalid");
    let sirac = root().join("configs/sirac.json");
    let b = write(
        &dir,
        "bad.json",
        &format!(
            r#"{{"scenario": {sirac:?}, "studies": [{{"name": "s", "kind": "sweep", "paths": [{{"path": "release.altitude", "valuez": [1]}}]}}]}}"#
        ),
    );
    let r = paradyn(&["batch", &b, "--out", dir.join("o").to_str().unwrap()]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("bad.json")
            && r.stderr.contains("studies[0].paths[0]")
            && r.stderr.contains("valuez"),
        "{}",
        r.stderr
    );
    let b = write(&dir, "bad2.json", r#"{"scenario": "nope.json", "studies": []}"#);
    let r = paradyn(&["batch", &b, "--out", dir.join("o2").to_str().unwrap()]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("nope.json"), "{}", r.stderr);
    let b = write(
        &dir,
        "bad3.json",
        &format!(
            r#"{{"scenario": {sirac:?}, "studies": [{{"name": "m", "kind": "monte-carlo", "samples": 5, "seed": 1, "dispersions": [{{"path": "store.colour", "distribution": "normal", "sd": 1}}]}}]}}"#
        ),
    );
    let r = paradyn(&["batch", &b, "--out", dir.join("o3").to_str().unwrap()]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("studies[0].dispersions[0].path"),
        "{}",
        r.stderr
    );
}

#[test]
fn report_renders_in_headless_chromium() {
    let dir = scratch("batch-browser");
    let b = small_batch(&dir, 8, "");
    let out = dir.join("out");
    paradyn(&["batch", &b, "--out", out.to_str().unwrap()]).ok();
    let script = root().join(".ci/browser-test.sh");
    let r = std::process::Command::new("bash")
        .arg(&script)
        .arg(&out)
        .output()
        .expect("run .ci/browser-test.sh");
    let stderr = String::from_utf8_lossy(&r.stderr);
    let stdout = String::from_utf8_lossy(&r.stdout);
    eprint!("{stderr}");
    assert!(r.status.success(), "browser test failed:\n{stdout}\n{stderr}");
}

/// Every file under `dir` (hidden ones too) with its bytes.
fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p.clone());
                v.push((p.display().to_string(), Vec::new()));
            } else {
                v.push((p.display().to_string(), fs::read(&p).unwrap()));
            }
        }
    }
    v.sort();
    v
}

#[test]
fn resume_refuses_a_directory_that_is_not_a_run_of_this_batch() {
    let dir = scratch("batch-resume-foreign");
    let b = small_batch(&dir, 4, "");
    // A user's directory with files named like the batch's outputs.
    let user = dir.join("user");
    fs::create_dir_all(user.join("data")).unwrap();
    fs::write(user.join("summary.json"), "{\"mine\": true}\n").unwrap();
    fs::write(user.join("report.md"), "# my notes\n").unwrap();
    fs::write(user.join("data/alt-points.csv"), "a,b\n1,2\n").unwrap();
    let before = tree(&user);
    let r = paradyn(&["batch", &b, "--out", user.to_str().unwrap(), "--resume"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("not a paradyn batch run") && r.stderr.contains(".paradyn-batch.json"),
        "{}",
        r.stderr
    );
    assert_eq!(tree(&user), before, "the user's directory is byte-identical");

    // A run of another batch file (another path and other contents) is refused by name.
    let other_dir = dir.join("other");
    fs::create_dir(&other_dir).unwrap();
    let other = write(
        &other_dir,
        "other.json",
        &format!(
            r#"{{"scenario": {:?}, "studies": [{{"name": "flight", "kind": "flight"}}]}}"#,
            root().join("configs/sirac.json")
        ),
    );
    let out = dir.join("out");
    paradyn(&["batch", &other, "--out", out.to_str().unwrap()]).ok();
    let manifest: serde_json::Value = serde_json::from_str(&read(&out.join(".paradyn-batch.json"))).unwrap();
    assert_eq!(
        Path::new(manifest["batch_file"].as_str().unwrap()),
        Path::new(&other).canonicalize().unwrap()
    );
    let before = tree(&out);
    let r = paradyn(&["batch", &b, "--out", out.to_str().unwrap(), "--resume"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("another batch file") && r.stderr.contains("other.json"),
        "{}",
        r.stderr
    );
    assert_eq!(tree(&out), before, "the other run is untouched");

    // What a `kill -9` leaves: an unlocked lock file with a dead pid, a temporary file.
    fs::write(out.join(".paradyn-batch.lock"), "999999999\n").unwrap();
    fs::write(out.join("studies/.flight.json.tmp-999999999-0"), "{").unwrap();
    // The same batch file moved elsewhere (same contents) may resume its run; the stale lock
    // is taken over and the stale temporary file removed.
    let moved = write(&dir, "moved.json", &read(Path::new(&other)));
    let r = paradyn(&["batch", &moved, "--out", out.to_str().unwrap(), "--resume"]).ok();
    assert!(r.stdout.contains("(reused)"), "{}", r.stdout);
    assert!(
        !out.join(".paradyn-batch.lock").exists(),
        "the lock file is removed at the end"
    );
}

/// A batch that runs for minutes in a debug build (a 200 000-sample Monte Carlo on one
/// thread) after a quick flight study.
fn slow_batch(dir: &Path) -> String {
    batch_file(
        dir,
        "slow.json",
        r#""studies": [
  {"name": "flight", "kind": "flight"},
  {"name": "mc", "kind": "monte-carlo", "samples": 200000, "seed": 1,
    "dispersions": [{"path": "store.mass", "distribution": "normal", "sd": "1 %"}]}]"#,
    )
}

fn spawn_batch(batch: &str, out: &Path) -> KillOnDrop {
    KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_paradyn"))
            .args(["batch", batch, "--out", out.to_str().unwrap(), "--jobs", "1"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

/// Wait (bounded) until `path` exists while `child` runs.
fn wait_for(child: &mut Child, path: &Path) {
    let start = Instant::now();
    while !path.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the batch ended before {} appeared",
            path.display()
        );
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no {}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_second_run_into_a_locked_out_exits_2_naming_the_pid_and_sigterm_cleans_up() {
    let dir = scratch("batch-lock");
    let b = slow_batch(&dir);
    let out = dir.join("out");
    let mut guard = spawn_batch(&b, &out);
    let first = &mut guard.0;
    // The first run holds the lock once its manifest is written; the flight study is stored
    // while the Monte Carlo runs.
    wait_for(first, &out.join("studies/flight.json"));
    let lock = read(&out.join(".paradyn-batch.lock"));
    assert_eq!(lock.trim(), first.id().to_string());
    let before = tree(&out);
    for resume in [false, true] {
        let mut args = vec!["batch", &b, "--out", out.to_str().unwrap()];
        if resume {
            args.push("--resume");
        }
        let second = paradyn(&args);
        assert_eq!(second.code, 2, "{}", second.stderr);
        assert!(
            second.stderr.contains(&format!("pid {}", first.id())),
            "{}",
            second.stderr
        );
    }
    assert!(first.try_wait().unwrap().is_none(), "the first run goes on");
    // The first run goes on writing while the second ones run: its Monte Carlo appends to
    // the staged samples table and adds checkpoint chunks (each written once, atomically).
    // Everything else is unchanged, and so is every chunk that existed before.
    let after = tree(&out);
    let in_progress = |p: &str| p.contains(".tmp-") || p.contains(".partial-") || p.contains(".chunks");
    let settled = |t: &[(String, Vec<u8>)]| -> Vec<(String, Vec<u8>)> {
        t.iter().filter(|(p, _)| !in_progress(p)).cloned().collect()
    };
    assert_eq!(
        settled(&after),
        settled(&before),
        "the second runs touched nothing"
    );
    for chunk in before
        .iter()
        .filter(|(p, _)| p.contains(".chunks/") && !p.contains(".tmp-"))
    {
        assert!(after.contains(chunk), "checkpoint {} changed", chunk.0);
    }
    // The Monte Carlo streams its samples table into a staged file beside the stored studies.
    let staged_table = |out: &Path| {
        staging_files(out)
            .into_iter()
            .any(|p| p.contains(".mc-samples.csv.tmp-"))
    };
    assert!(staged_table(&out), "{:?}", staging_files(&out));
    // SIGTERM: the first run ends by the signal and leaves no staging file and no lock file;
    // the finished study and the manifest stay for --resume.
    let kill = Command::new("kill")
        .args(["-TERM", &first.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = first.wait().unwrap();
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), Some(15), "{status:?}");
    assert_eq!(staging_files(&out), Vec::<String>::new());
    assert!(
        !out.join("studies/mc-samples.csv").exists(),
        "the unfinished table is not stored"
    );
    assert!(!out.join(".paradyn-batch.lock").exists());
    assert!(out.join("studies/flight.json").is_file() && out.join(".paradyn-batch.json").is_file());
}

#[test]
fn batch_out_as_a_symlink_is_refused() {
    let dir = scratch("batch-out-link");
    let b = small_batch(&dir, 4, "");
    fs::create_dir(dir.join("real")).unwrap();
    std::os::unix::fs::symlink(dir.join("real"), dir.join("link")).unwrap();
    for extra in [None, Some("--resume")] {
        let mut args = vec!["batch", &b, "--out", "link"];
        args.extend(extra);
        let r = paradyn_in(&dir, &args);
        assert_eq!(r.code, 2, "{}", r.stderr);
        assert!(r.stderr.contains("symbolic link"), "{}", r.stderr);
        assert_eq!(fs::read_dir(dir.join("real")).unwrap().count(), 0);
    }
}

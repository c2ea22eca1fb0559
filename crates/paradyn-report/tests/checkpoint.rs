//! Checkpointed Monte Carlo and sweeps (issue 8 item 14): a study run in chunks, resumed
//! from any subset of its stored chunks, or merged from parts flown anywhere, gives exactly
//! the result of one uninterrupted run; a chunk of another study is never used.
use std::collections::BTreeMap;
use std::sync::Mutex;

use paradyn_report::spec::Kind;
use paradyn_report::study::{self, monte_carlo, sweep, Checkpoints, Output, CHUNK};
use paradyn_report::{run_batch, Batch, BatchFile, Hooks, StudyResult};

const SIRAC: &str = include_str!("../../../configs/sirac.json");

/// A batch of the standard case: a Monte Carlo of `samples` samples and a sweep of
/// `sweep_points` release heights (both more than one chunk when above [`CHUNK`]).
fn batch(samples: usize, seed: u64, sweep_points: usize) -> Batch {
    let text = format!(
        r#"{{"scenario": "sirac.json",
  "limits": {{"max_impact_velocity": "7 m/s", "max_opening_load": {{"drag": "45 kN"}}}},
  "studies": [
    {{"name": "mc", "kind": "monte-carlo", "samples": {samples}, "seed": {seed},
      "dispersions": [
        {{"path": "store.mass", "distribution": "normal", "sd": "1 %"}},
        {{"path": "parachutes.drag.filling.c", "distribution": "triangular", "half_width": "10 %"}},
        {{"path": "sequence.timer1.trigger.time", "distribution": "uniform", "half_width": "20 ms"}}]}},
    {{"name": "alt", "kind": "sweep",
      "paths": [{{"path": "release.altitude", "from": "300 m", "to": "900 m", "steps": {sweep_points}}}]}}]}}"#
    );
    let f = BatchFile::parse(&text).expect("batch");
    Batch::resolve(&f, SIRAC, "sirac.json").expect("resolve")
}

/// Chunks kept in memory; records which keys were written.
#[derive(Default)]
struct Memory {
    chunks: Mutex<BTreeMap<(String, String), Vec<u8>>>,
    written: Mutex<Vec<String>>,
}

impl Checkpoints for Memory {
    fn load(&self, study: &str, key: &str) -> Option<Vec<u8>> {
        self.chunks
            .lock()
            .unwrap()
            .get(&(study.to_string(), key.to_string()))
            .cloned()
    }
    fn store(&self, study: &str, key: &str, bytes: &[u8]) {
        self.chunks
            .lock()
            .unwrap()
            .insert((study.to_string(), key.to_string()), bytes.to_vec());
        self.written.lock().unwrap().push(format!("{study}/{key}"));
    }
}

fn run(b: &Batch, store: Option<&Memory>) -> Vec<StudyResult> {
    let hooks = Hooks {
        checkpoints: store.map(|s| s as &dyn Checkpoints),
        ..Hooks::silent()
    };
    run_batch(b, &[], "test", &hooks)
}

/// Everything of a result but the wall-clock time, as JSON text (bit-exact numbers).
fn content(r: &[StudyResult]) -> String {
    let v: Vec<_> = r
        .iter()
        .map(|r| {
            let mut r = r.clone();
            r.elapsed_s = 0.0;
            r
        })
        .collect();
    serde_json::to_string(&v).unwrap()
}

fn output_text(o: &Output) -> String {
    serde_json::to_string(&(
        &o.summary,
        &o.findings,
        &o.tables,
        &o.figures,
        o.failed_items,
        &o.failure_examples,
    ))
    .unwrap()
}

#[test]
fn chunked_run_and_resume_from_any_chunks_equal_the_uninterrupted_run() {
    let n = 2 * CHUNK as usize + 150;
    let b = batch(n, 42, CHUNK as usize + 20);
    let plain = run(&b, None);
    assert!(plain.iter().all(|r| r.status == paradyn_report::Status::Ok));
    // Checkpointed run: every chunk stored (3 of the Monte Carlo, 2 of the sweep).
    let mem = Memory::default();
    let chunked = run(&b, Some(&mem));
    assert_eq!(content(&chunked), content(&plain));
    let mut written = mem.written.lock().unwrap().clone();
    written.sort();
    assert_eq!(
        written,
        [
            "alt/points-0000000000-0000001000",
            "alt/points-0000001000-0000001020",
            "mc/samples-0000000000-0000001000",
            "mc/samples-0000001000-0000002000",
            "mc/samples-0000002000-0000002150",
        ]
    );
    // "Killed" after some chunks: drop the middle Monte-Carlo chunk and the sweep's last.
    {
        let mut c = mem.chunks.lock().unwrap();
        c.remove(&("mc".into(), "samples-0000001000-0000002000".into()));
        c.remove(&("alt".into(), "points-0000001000-0000001020".into()));
    }
    mem.written.lock().unwrap().clear();
    let resumed = run(&b, Some(&mem));
    assert_eq!(content(&resumed), content(&plain));
    // Only the missing chunks were flown again.
    let mut written = mem.written.lock().unwrap().clone();
    written.sort();
    assert_eq!(
        written,
        [
            "alt/points-0000001000-0000001020",
            "mc/samples-0000001000-0000002000"
        ]
    );
}

#[test]
fn a_chunk_of_another_study_or_a_damaged_one_is_not_used() {
    let n = CHUNK as usize + 10;
    let mem = Memory::default();
    run(&batch(n, 1, 3), Some(&mem));
    // Same study names and chunk keys, another seed: the stored chunks carry another digest.
    let other = batch(n, 2, 3);
    mem.written.lock().unwrap().clear();
    let reused = run(&other, Some(&mem));
    assert_eq!(content(&reused), content(&run(&other, None)));
    // Every Monte-Carlo chunk is flown again; the sweep, unchanged, reuses its chunk.
    let mut written = mem.written.lock().unwrap().clone();
    written.sort();
    assert_eq!(
        written,
        [
            "mc/samples-0000000000-0000001000",
            "mc/samples-0000001000-0000001010"
        ]
    );
    // A truncated chunk file is flown again, not trusted.
    {
        let mut c = mem.chunks.lock().unwrap();
        let t = c
            .get_mut(&("mc".into(), "samples-0000000000-0000001000".into()))
            .unwrap();
        t.truncate(t.len() / 2);
    }
    mem.written.lock().unwrap().clear();
    let again = run(&other, Some(&mem));
    assert_eq!(content(&again), content(&reused));
    assert_eq!(*mem.written.lock().unwrap(), ["mc/samples-0000000000-0000001000"]);
}

#[test]
fn parts_flown_separately_merge_to_the_whole_run_in_any_order() {
    let b = batch(230, 7, 3);
    let st = &b.studies[0];
    let Kind::MonteCarlo(spec) = &st.kind else {
        panic!("not a Monte Carlo")
    };
    let d = study::digest(&b, st, "test");
    let hooks = Hooks::silent();
    let whole = monte_carlo::run(st, spec, &d, &hooks).unwrap();
    let mut parts: Vec<_> = [(150, 230), (0, 17), (17, 150)]
        .iter()
        .map(|&(a, z)| monte_carlo::run_range(st, spec, &d, a..z, hooks.progress).unwrap())
        .collect();
    let merged = monte_carlo::merge(st, spec, &d, parts.clone(), &hooks).unwrap();
    assert_eq!(output_text(&merged), output_text(&whole));
    // A part read back from JSON is the same part, bit for bit.
    let text = serde_json::to_string(&parts[1]).unwrap();
    let back: monte_carlo::Part = serde_json::from_str(&text).unwrap();
    assert_eq!(back, parts[1]);

    // Gaps, overlaps and foreign parts are refused with a message saying which samples.
    let gap = monte_carlo::merge(st, spec, &d, parts[..2].to_vec(), &hooks).unwrap_err();
    assert!(gap.to_string().contains("samples 17..150 are missing"), "{gap}");
    let mut overlap = parts.clone();
    overlap.push(monte_carlo::run_range(st, spec, &d, 10..20, hooks.progress).unwrap());
    let e = monte_carlo::merge(st, spec, &d, overlap, &hooks).unwrap_err();
    assert!(e.to_string().contains("overlaps"), "{e}");
    parts[0].digest = "0123456789abcdef".into();
    let e = monte_carlo::merge(st, spec, &d, parts, &hooks).unwrap_err();
    assert!(e.to_string().contains("another study"), "{e}");
    let e = monte_carlo::run_range(st, spec, &d, 200..231, hooks.progress).unwrap_err();
    assert!(e.to_string().contains("sample_range"), "{e}");
}

#[test]
fn sweep_points_merge_to_the_whole_sweep() {
    let b = batch(1, 1, 7);
    let st = &b.studies[1];
    let Kind::Sweep(spec) = &st.kind else {
        panic!("not a sweep")
    };
    let ev = paradyn_design::Evaluator::new(&st.model, &st.limits).unwrap();
    let points: Vec<_> = (0..7).map(|k| sweep::fly_point(&ev, spec, k)).collect();
    let back: Vec<sweep::Point> = serde_json::from_str(&serde_json::to_string(&points).unwrap()).unwrap();
    assert_eq!(back, points);
    let plain = run(&b, None);
    let merged = sweep::merge(st, spec, &back).unwrap();
    assert_eq!(
        serde_json::to_string(&merged.tables).unwrap(),
        serde_json::to_string(&plain[1].tables).unwrap()
    );
}

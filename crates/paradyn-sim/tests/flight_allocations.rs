//! A flight's heap allocations are those of its summary and of its per-flight state, none per
//! step and none per piece (issue 12 item 5: per-flight strings and vectors out of the hot
//! path; the configuration and the evaluation of each piece reuse the flight's vectors). Counted by
//! dhat's global allocator in testing mode, as in `set_allocates_nothing.rs`; this file holds
//! only one test (both checks), so no other test thread allocates while it counts.
use paradyn_sim::{fly_summary, Model};

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

fn allocations() -> u64 {
    dhat::HeapStats::get().total_blocks
}

/// The allocations of one summary-only flight of `model`, its accepted steps and its pieces.
fn count(model: &Model) -> (u64, usize, usize) {
    let start = allocations();
    let s = fly_summary(model).expect("the drop lands");
    let (steps, pieces) = (s.solver.steps, s.solver.segments);
    drop(s);
    (allocations() - start, steps, pieces)
}

/// The standard drop in a uniform 2 m/s wind tabulated at `knots` heights from 0 to 1000 m:
/// each knot below the release height ends a piece where the store crosses it.
fn in_wind(knots: usize) -> Model {
    let mut v: serde_json::Value = serde_json::from_str(include_str!("../../../configs/sirac.json")).unwrap();
    let table: Vec<_> = (0..knots)
        .map(|i| serde_json::json!({"height": format!("{} m", 1000 * i / (knots - 1)), "speed": "2 m/s"}))
        .collect();
    v["wind"] = serde_json::json!(table);
    Model::from_value(&v).unwrap()
}

#[test]
fn a_flight_allocates_nothing_per_step_or_piece() {
    let _profiler = dhat::Profiler::builder().testing().build();
    // The first flight of the process builds the atmosphere's shared density table once.
    fly_summary(&Model::from_json_str(include_str!("../../../configs/sirac.json")).unwrap()).unwrap();
    per_step();
    per_piece();
}

fn per_step() {
    let text = include_str!("../../../configs/sirac.json");
    let low = Model::from_json_str(text).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
    // The same sequence, pieces and summary from 5000 m: several times the steps (with steps of
    // at most 2 s: the stiffly stable descent would otherwise cross the 630 s of the last piece
    // in steps of the default 10 s maximum, about twice the steps of the standard flight).
    v["release"]["altitude"] = serde_json::json!("5000 m");
    v["solver"] = serde_json::json!({"max_step": "2 s"});
    let high = Model::from_value(&v).unwrap();
    let (a_low, steps_low, _) = count(&low);
    let (a_high, steps_high, _) = count(&high);
    assert!(steps_high > 3 * steps_low, "{steps_high} vs {steps_low} steps");
    assert_eq!(
        a_low, a_high,
        "allocations at 1500 ft ({steps_low} steps) and at 5000 m ({steps_high} steps)"
    );
    // A second flight of the same model allocates the same again (nothing cached, nothing leaked).
    assert_eq!(count(&low).0, a_low);
}

fn per_piece() {
    // Knots at 0 and 1000 m (none crossed in flight) against one every 50 m (nine crossed
    // below the release at 457 m).
    let (few, many) = (in_wind(2), in_wind(21));
    let (a_few, _, pieces_few) = count(&few);
    let (a_many, _, pieces_many) = count(&many);
    assert!(
        pieces_many >= pieces_few + 9,
        "{pieces_many} vs {pieces_few} pieces"
    );
    assert_eq!(
        a_few, a_many,
        "allocations with {pieces_few} and with {pieces_many} pieces"
    );
}

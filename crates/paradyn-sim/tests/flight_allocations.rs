//! A flight's heap allocations are those of its summary and of its per-flight state, none per
//! step and none per piece (issue 12 item 5: per-flight strings and vectors out of the hot
//! path; the configuration and the evaluation of each piece reuse the flight's vectors), and
//! the per-flight state is the short list in [`WORKING`]. Counted by dhat's global allocator in
//! testing mode, as in `set_allocates_nothing.rs`; this file holds only one test (all checks),
//! so no other test thread allocates while it counts.
use paradyn_sim::{fly_summary, Model, Summary};

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

fn allocations() -> u64 {
    dhat::HeapStats::get().total_blocks
}

/// The allocations of one summary-only flight of `model`, its accepted steps and its pieces.
fn count(model: &Model) -> (u64, usize, usize) {
    let (a, s) = count_with(model);
    (a, s.solver.steps, s.solver.segments)
}

/// The allocations of one summary-only flight of `model`, and its summary.
fn count_with(model: &Model) -> (u64, Summary) {
    let start = allocations();
    let s = fly_summary(model).expect("the drop lands");
    (allocations() - start, s)
}

/// The heap blocks a summary owns: its strings and vectors that hold something.
fn owned_blocks(s: &Summary) -> u64 {
    let string = |t: &String| u64::from(t.capacity() > 0);
    let vec = |n: usize| u64::from(n > 0);
    let mut n = string(&s.name);
    n += vec(s.parachutes.capacity());
    n += s
        .parachutes
        .iter()
        .map(|p| string(&p.name) + vec(p.stages.capacity()))
        .sum::<u64>();
    n += vec(s.events.capacity());
    n += s
        .events
        .iter()
        .map(|e| string(&e.name) + e.not_fired_because.as_ref().map_or(0, string))
        .sum::<u64>();
    n += vec(s.stages.capacity());
    n += s.stages.iter().map(|st| string(&st.configuration)).sum::<u64>();
    n += vec(s.notes.capacity());
    n += s.notes.iter().map(string).sum::<u64>();
    n
}

/// What a flight allocates besides its summary, at most: the canopies' states, the events'
/// states, the knots, the stages' attached canopies, the piece configuration's terms, the
/// evaluation's loads and slack flags, the events firing at one instant, the tracked peak
/// quantities, the refinements' evaluations in a step, the armed height triggers and the
/// active impulses (one vector each), plus [`varying`].
const WORKING: u64 = 12;

/// The working state beyond [`WORKING`]: the stage records of each canopy that filled (one
/// vector each; a reefed canopy's grows once past four stages, none here) and, with a wind
/// table, its track-frame copy, its knots and their growth as the atmosphere's kink joins them.
fn varying(wind_table: bool, s: &Summary) -> u64 {
    let canopies = s.parachutes.iter().filter(|p| !p.stages.is_empty()).count() as u64;
    canopies + if wind_table { 3 } else { 0 }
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
    per_flight();
}

/// Beside its summary's own strings and vectors, a flight allocates only its working state.
fn per_flight() {
    for (text, wind_table) in [
        (include_str!("../../../configs/sirac.json"), false),
        (include_str!("../../../configs/sirac-crosswind.json"), true),
        (include_str!("../../../configs/sirac-reefed.json"), false),
    ] {
        let model = Model::from_json_str(text).unwrap();
        let (a, s) = count_with(&model);
        let owned = owned_blocks(&s);
        let (working, expected) = (a - owned, WORKING + varying(wind_table, &s));
        assert!(
            working <= expected,
            "{}: {a} allocations, {owned} kept by the summary, {working} working (at most {expected} expected)",
            s.name
        );
        eprintln!(
            "{}: {a} allocations, {owned} kept by the summary, {working} working",
            s.name
        );
    }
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

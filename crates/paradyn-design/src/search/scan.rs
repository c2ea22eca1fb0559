//! The adaptive scan and the bisection of its feasibility changes (the algorithm of the
//! module doc of [`crate::search`]), in the order a search runs them: the coarse points,
//! the refinement rounds, the bisection of every change, and the report.
use paradyn_sim::model::Param;
use paradyn_sim::Summary;
use rayon::prelude::*;

use super::closing::{self, secant_root, Flown, Probes};
use super::{BestInfeasible, Crossing, Direction, Extreme, ScanOptions, ScanRow, SearchReport, WarmStart};
use crate::constraints::Evaluation;
use crate::error::{DesignError, DesignOption, Result};
use crate::variant::{Evaluator, Setting};

/// One evaluated point.
#[derive(Debug, Clone)]
struct Sample {
    x: f64,
    eval: Evaluation,
    summary: Summary,
    /// Fired events and fully opened canopies: where constraint values may jump.
    state: Vec<bool>,
    /// Position on the evenly spaced grid of the scan, if it is one of its values.
    grid: Option<usize>,
}

/// Flies one parameter of a fixed model.
pub(crate) struct Line<'a> {
    pub ev: Evaluator<'a>,
    pub param: Param,
    pub label: &'a str,
    pub unit: &'static str,
}

impl Flown for Sample {
    fn x(&self) -> f64 {
        self.x
    }
    fn feasible(&self) -> bool {
        self.eval.feasible
    }
    fn worst_slack(&self) -> f64 {
        self.eval.worst_slack
    }
}

impl Line<'_> {
    fn at(&self, x: f64) -> Result<Sample> {
        self.at_grid(x, None)
    }

    fn at_grid(&self, x: f64, grid: Option<usize>) -> Result<Sample> {
        let a = self.ev.fly(&[Setting::new(self.label, self.param, x)])?;
        let mut state: Vec<bool> = a.summary.events.iter().map(|e| e.fired).collect();
        state.extend(a.summary.parachutes.iter().map(|p| p.full_open_time.is_some()));
        Ok(Sample {
            x,
            eval: a.evaluation,
            summary: a.summary,
            state,
            grid,
        })
    }

    fn many(&self, xs: &[(f64, Option<usize>)]) -> Result<Vec<Sample>> {
        xs.par_iter().map(|&(x, k)| self.at_grid(x, k)).collect()
    }

    /// [`Line::many`], with `side`'s flight beside the batch when it is still to fly and the
    /// batch has an odd number of points (on two threads one of them would wait for the
    /// batch's last flight).
    fn many_beside(&self, xs: &[(f64, Option<usize>)], side: &mut Side) -> Result<Vec<Sample>> {
        match *side {
            Side::Pending(x) if xs.len() % 2 == 1 => {
                let (batch, flown) = rayon::join(|| self.many(xs), || self.at(x).map(|s| s.eval));
                *side = Side::Flown(flown);
                batch
            }
            _ => self.many(xs),
        }
    }
}

/// A flight a search needs but whose result no point of the scan depends on (the scenario's
/// own value, for the full report), flown in the first round that leaves a thread idle.
enum Side {
    /// Nothing to fly.
    None,
    /// To fly at this value.
    Pending(f64),
    /// Flown: its constraints, or its error, reported where the flight would otherwise have
    /// been flown (after the bisections), so errors keep their precedence.
    Flown(Result<Evaluation>),
}

/// Coarse points flown per batch by the early-stopping (inner) search.
const EARLY_BATCH: usize = 2;
/// Fewest intervals between the grid values a full scan flies first.
const MIN_COARSE_INTERVALS: usize = 4;
/// Refinement rounds: each at least halves the widest refined interval, so 64 exceed any range.
const MAX_ROUNDS: usize = 64;
/// Bisection steps per feasibility change.
const MAX_BISECTIONS: usize = 200;
/// Most halvings of the grid step [`Lattice`] indexes (beyond, plain bisection).
const MAX_HINT_HALVINGS: u32 = 62;

/// The flights a search has used against its budget.
struct Budget<'a> {
    used: usize,
    limit: usize,
    label: &'a str,
}

impl Budget<'_> {
    /// Account for `more` flights, or fail when they would exceed the budget.
    fn take(&mut self, more: usize) -> Result<()> {
        if self.used + more > self.limit {
            return Err(DesignError::Budget {
                what: format!("the search over {}", self.label),
                limit: self.limit,
            });
        }
        self.used += more;
        Ok(())
    }

    /// Whether `more` flights fit in the budget.
    fn has_room(&self, more: usize) -> bool {
        self.used + more <= self.limit
    }
}

/// `n` evenly spaced values over `lo..hi`, ends included (the last exactly `hi`).
fn initial_points(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            if i + 1 == n {
                hi
            } else {
                lo + (hi - lo) * i as f64 / (n - 1) as f64
            }
        })
        .collect()
}

/// The grid positions a full scan flies first: every `step`-th of the `n` evenly spaced values
/// and the last one, `step` the largest power of two that leaves at least
/// [`MIN_COARSE_INTERVALS`] intervals.
fn coarse_indices(n: usize) -> Vec<usize> {
    let mut step = 1;
    while (n - 1) / (2 * step) >= MIN_COARSE_INTERVALS {
        step *= 2;
    }
    let mut out: Vec<usize> = (0..n).step_by(step).collect();
    if out.last() != Some(&(n - 1)) {
        out.push(n - 1);
    }
    out
}

/// Something could change between `a` and `b` (interval `i` of the sorted samples `s`): their
/// feasibility differs, their discrete state differs, or the constraint slacks allow a change
/// inside when each row `r` changes at most at twice the steepest secant slope `S_r` of its
/// relative slack over the interval and its neighbours (see [`Secants::steepest`]). Under that
/// bound a row with slacks `m_a`, `m_b` can reach zero inside iff
/// `|m_a| + |m_b| < 2·S_r·(b − a)`, and it stays negative throughout iff both are negative and
/// `|m_a| + |m_b| ≥ 2·S_r·(b − a)`.
/// Between two feasible ends an infeasible window needs one row that can reach zero (every
/// row is tested, not only the worst: a row heading for its limit under a flat worst slack,
/// another row's, is a change coming); between two infeasible ends a feasible window needs
/// every row non-negative somewhere, so no row that stays negative throughout.
fn needs_refining(s: &[Sample], secants: &Secants, i: usize) -> bool {
    let (a, b) = (&s[i], &s[i + 1]);
    if a.eval.feasible != b.eval.feasible || !secants.same_state[i] {
        return true;
    }
    let rows = a.eval.values.len().min(b.eval.values.len());
    let w = b.x - a.x;
    let row = |r: usize| (slack(a, r), slack(b, r), 2.0 * secants.steepest(i, r) * w);
    slack_allows_change(a.eval.feasible, (0..rows).map(row))
}

/// The slack half of [`needs_refining`]: `rows` holds, per constraint row, its relative slacks
/// at the two ends and the most it can change across the interval and back (`2·S_r·width`);
/// `feasible` is the ends' common feasibility.
fn slack_allows_change(feasible: bool, mut rows: impl Iterator<Item = (f64, f64, f64)>) -> bool {
    if feasible {
        rows.any(|(ma, mb, reach)| ma.abs() + mb.abs() < reach)
    } else {
        !rows.any(|(ma, mb, reach)| ma < 0.0 && mb < 0.0 && -(ma + mb) >= reach)
    }
}

/// Relative slack of constraint row `r` at `p`.
fn slack(p: &Sample, r: usize) -> f64 {
    p.eval.values.get(r).map_or(f64::INFINITY, |v| v.relative_slack)
}

/// The secant slope of row `r`'s relative slack over interval `i` of the sorted samples; 0
/// over an interval whose ends differ in discrete state (`same_state` false: a jump, not a
/// slope; that interval is refined for the state itself) or where the row is missing.
fn secant(s: &[Sample], i: usize, r: usize, same_state: bool) -> f64 {
    let (a, b) = (&s[i], &s[i + 1]);
    let d = (slack(b, r) - slack(a, r)).abs() / (b.x - a.x);
    if !same_state || !d.is_finite() {
        return 0.0;
    }
    d
}

/// One round's [`secant`] of every interval and row and whether each interval's ends share
/// their discrete state, computed once: each interval's test reads the secants of its
/// neighbours too, and the rounds run between the flights, one thread waiting.
struct Secants {
    same_state: Vec<bool>,
    /// `slopes[i * rows + r]`: interval `i`, row `r`.
    slopes: Vec<f64>,
    rows: usize,
}

impl Secants {
    fn new(s: &[Sample]) -> Self {
        let same_state: Vec<bool> = s.windows(2).map(|w| w[0].state == w[1].state).collect();
        let rows = s.iter().map(|p| p.eval.values.len()).max().unwrap_or(0);
        let slopes = (0..same_state.len())
            .flat_map(|i| (0..rows).map(move |r| (i, r)))
            .map(|(i, r)| secant(s, i, r, same_state[i]))
            .collect();
        Self {
            same_state,
            slopes,
            rows,
        }
    }

    fn at(&self, i: usize, r: usize) -> f64 {
        self.slopes[i * self.rows + r]
    }

    /// The steepest secant slope of row `r` over interval `i` and its two neighbours.
    fn steepest(&self, i: usize, r: usize) -> f64 {
        let mut slope = self.at(i, r);
        if i > 0 {
            slope = slope.max(self.at(i - 1, r));
        }
        if i + 1 < self.same_state.len() {
            slope = slope.max(self.at(i + 1, r));
        }
        slope
    }
}

/// The points that halve the intervals of the sorted samples that need it: an interval
/// between two grid values more than one grid step apart is halved at the grid value in its
/// middle (whatever its width: the grid is what a full scan promises to fly where anything
/// could happen); any other interval at its midpoint while it is wider than `resolution`.
fn to_refine(s: &[Sample], grid: &[f64], resolution: f64) -> Vec<(f64, Option<usize>)> {
    let secants = Secants::new(s);
    let mut out = Vec::new();
    for i in 0..s.len().saturating_sub(1) {
        let (a, b) = (&s[i], &s[i + 1]);
        let coarse = match (a.grid, b.grid) {
            (Some(j), Some(k)) if k > j + 1 => Some((j + k) / 2),
            _ => None,
        };
        if coarse.is_none() && b.x - a.x <= resolution {
            continue;
        }
        if needs_refining(s, &secants, i) {
            out.push(match coarse {
                Some(k) => (grid[k], Some(k)),
                None => (0.5 * (a.x + b.x), None),
            });
        }
    }
    out
}

/// The coarse scan, then the refinement rounds: the sorted samples.
fn scan_and_refine(
    line: &Line<'_>,
    range: (f64, f64),
    scan: &ScanOptions,
    early_stop: bool,
    warm: Option<&WarmStart>,
    side: &mut Side,
    budget: &mut Budget<'_>,
) -> Result<Vec<Sample>> {
    let grid = initial_points(range.0, range.1, scan.points);
    let mut samples: Vec<Sample> = Vec::new();
    if early_stop {
        // Without the full report a lowest-value search only needs the coarse points up to
        // the first feasible one: evaluate them bottom-up in small batches and stop there;
        // warm-started, the previous search's seeds and every grid value below them first.
        let all: Vec<(f64, Option<usize>)> = grid.iter().enumerate().map(|(k, &x)| (x, Some(k))).collect();
        let mut rest = &all[..];
        let inside = |x: &&f64| **x >= range.0 && **x <= range.1;
        let seeds: Vec<f64> = warm.map_or(Vec::new(), |w| w.seeds.iter().filter(inside).copied().collect());
        if let Some(&top) = seeds.last() {
            let below = all.iter().take_while(|(x, _)| *x <= top).count();
            let mut first = all[..below].to_vec();
            let off_grid = seeds.iter().filter(|x| !grid.contains(x));
            first.extend(off_grid.map(|&x| (x, None)));
            budget.take(first.len())?;
            samples.extend(line.many(&first)?);
            rest = &all[below..];
            let cell = cell_width(&grid, scan.resolution);
            gallop(line, &mut samples, top, cell, rest.first().map(|p| p.0), budget)?;
            samples.sort_by(|a, b| a.x.total_cmp(&b.x));
        }
        for chunk in rest.chunks(EARLY_BATCH) {
            if samples.iter().any(|s| s.eval.feasible) {
                break;
            }
            budget.take(chunk.len())?;
            samples.extend(line.many(chunk)?);
        }
        // Every grid value below the lowest feasible sample is flown: no coarse interval is
        // left below it.
    } else {
        let first: Vec<(f64, Option<usize>)> = coarse_indices(grid.len())
            .into_iter()
            .map(|k| (grid[k], Some(k)))
            .collect();
        budget.take(first.len())?;
        samples.extend(line.many_beside(&first, side)?);
    }
    for _round in 0..MAX_ROUNDS {
        // Without the full report only the samples up to the lowest feasible one decide the
        // answer; the intervals below it never look above it (their neighbours are below or
        // the interval that holds the change, which is refined whatever its neighbours).
        let upto = match samples.iter().position(|s| s.eval.feasible) {
            Some(f) if early_stop => f + 1,
            _ => samples.len(),
        };
        let new = to_refine(&samples[..upto], &grid, scan.resolution);
        if new.is_empty() {
            break;
        }
        budget.take(new.len())?;
        samples.extend(line.many_beside(&new, side)?);
        samples.sort_by(|a, b| a.x.total_cmp(&b.x));
    }
    Ok(samples)
}

/// The width of the intervals the scan stops refining at: the grid step halved until it is
/// within `resolution`.
fn cell_width(grid: &[f64], resolution: f64) -> f64 {
    let mut w = grid.get(1).map_or(resolution, |g| g - grid[0]);
    while w > resolution {
        w *= 0.5;
    }
    w
}

/// With no feasible sample yet, fly `top + cell·2^k`, k = 0, 1, …, below `next` (the next
/// grid value, else the range's top is the last grid value already flown) until one is
/// feasible: a warm search whose answer moved up finds its bracket near the previous one.
fn gallop(
    line: &Line<'_>,
    samples: &mut Vec<Sample>,
    top: f64,
    cell: f64,
    next: Option<f64>,
    budget: &mut Budget<'_>,
) -> Result<()> {
    let mut step = cell;
    while !samples.iter().any(|s| s.eval.feasible) {
        let x = top + step;
        if next.is_none_or(|n| x >= n) || !x.is_finite() {
            break;
        }
        budget.take(1)?;
        samples.push(line.at(x)?);
        step *= 2.0;
    }
    Ok(())
}

/// Bisect the change between `a` and `b` to `tolerance`; with a hint (the previous warm
/// search's answer, and the lattice of the cold bisection's values) see [`bisect_from_hint`].
fn bisect_change(
    line: &Line<'_>,
    a: &Sample,
    b: &Sample,
    tolerance: f64,
    hint: Option<(f64, Lattice)>,
    budget: &mut Budget<'_>,
) -> Result<(Crossing, Sample)> {
    let (l, u, bisected) = match hint.filter(|_| b.x - a.x > tolerance) {
        Some((h, lattice)) => bisect_from_hint(line, (a, b), (lattice, h), tolerance, budget)?,
        None => bisect_plain(line, a, b, tolerance, budget)?,
    };
    let (feas, infeas) = if l.eval.feasible { (&l, &u) } else { (&u, &l) };
    let crossing = Crossing {
        direction: if u.eval.feasible {
            Direction::BecomesFeasible
        } else {
            Direction::BecomesInfeasible
        },
        lower: l.x,
        upper: u.x,
        feasible_value: feas.x,
        bisected,
        violated: infeas.eval.violated(),
    };
    Ok((crossing, feas.clone()))
}

/// Bisection of `a`–`b` to `tolerance`: the final ends, and whether it got there. Closed by
/// [`closing::close`] on plain bisection's own values (its final bracket to the last bit
/// where the feasibility changes once inside), flying both ends of the first predicted
/// final bracket in parallel.
fn bisect_plain(
    line: &Line<'_>,
    a: &Sample,
    b: &Sample,
    tolerance: f64,
    budget: &mut Budget<'_>,
) -> Result<(Sample, Sample, bool)> {
    let fly = |xs: &[f64]| {
        let n = if budget.has_room(xs.len()) { xs.len() } else { 1 };
        budget.take(n)?;
        let at: Vec<(f64, Option<usize>)> = xs[..n].iter().map(|&x| (x, None)).collect();
        line.many(&at)
    };
    closing::close(
        a.clone(),
        b.clone(),
        tolerance,
        MAX_BISECTIONS,
        Probes::PairFirst,
        fly,
    )
}

/// The values the cold search's bisection ends on: `lo + k·δ`, `δ` the grid step halved until
/// it is within `tolerance` (a cold scan's intervals are the grid's steps halved, and
/// bisection halves them to that spacing). `None` when more than [`MAX_HINT_HALVINGS`] halvings.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Lattice {
    lo: f64,
    delta: f64,
}

impl Lattice {
    pub(crate) fn new(range: (f64, f64), points: usize, tolerance: f64) -> Option<Self> {
        let step = (range.1 - range.0) / (points - 1) as f64;
        let halvings = (step / tolerance).log2().ceil().max(0.0);
        (halvings <= MAX_HINT_HALVINGS as f64).then(|| Self {
            lo: range.0,
            delta: step / (1u64 << halvings as u32) as f64,
        })
    }

    fn index(&self, x: f64) -> u64 {
        ((x - self.lo) / self.delta).round().max(0.0) as u64
    }

    fn at(&self, k: u64) -> f64 {
        self.lo + self.delta * k as f64
    }
}

/// Bisection of `a`–`b` on the lattice of the cold bisection's final values, starting from
/// the one at `hint` (the previous answer; the value just below it is not flown with it: in
/// the 3-variable optimisation the change had moved past that pair in 861 of 914 searches);
/// then the narrowed bracket is closed on the same values, each probe at the predicted change ([`predicted_index`]: from the feasible side once two
/// feasible values are known), a midpoint whenever the last three probes did not halve the
/// bracket. The final bracket is two neighbouring values, so where the feasibility changes
/// once in `a`–`b` the answer is the cold search's, whatever the hint, the probes and
/// whatever samples bracket it.
fn bisect_from_hint(
    line: &Line<'_>,
    (a, b): (&Sample, &Sample),
    (lattice, hint): (Lattice, f64),
    tolerance: f64,
    budget: &mut Budget<'_>,
) -> Result<(Sample, Sample, bool)> {
    let mut ends = LatticeBracket {
        lo: (lattice.index(a.x), a.clone()),
        hi: (lattice.index(b.x), b.clone()),
        feasible_before: None,
    };
    let j = lattice.index(hint);
    if j > ends.lo.0 && j < ends.hi.0 {
        budget.take(1)?;
        let m = line.at(lattice.at(j))?;
        ends.narrow(j, m);
    }
    let mut gaps: Vec<u64> = Vec::new();
    while ends.hi.0 > ends.lo.0 + 1 {
        let gap = ends.hi.0 - ends.lo.0;
        let stalled = gaps.len() >= 3 && 2 * gap > gaps[gaps.len() - 3];
        gaps.push(gap);
        let k = match predicted_index(&ends).filter(|_| !stalled) {
            Some(k) => k,
            None => ends.lo.0 + gap / 2,
        };
        budget.take(1)?;
        let m = line.at(lattice.at(k))?;
        ends.narrow(k, m);
    }
    let LatticeBracket { lo, hi, .. } = ends;
    if hi.1.x - lo.1.x > tolerance {
        // Ends off the lattice (a resolution finer than the tolerance): finish plainly.
        return bisect_plain(line, &lo.1, &hi.1, tolerance, budget);
    }
    Ok((lo.1, hi.1, true))
}

/// A bracket of lattice indices and their samples, with the feasible end the last probe on
/// the feasible side replaced.
struct LatticeBracket {
    lo: (u64, Sample),
    hi: (u64, Sample),
    feasible_before: Option<(u64, Sample)>,
}

impl LatticeBracket {
    /// Replace the end on `m`'s side of the change by `(k, m)`.
    fn narrow(&mut self, k: u64, m: Sample) {
        let end = if m.eval.feasible == self.lo.1.eval.feasible {
            &mut self.lo
        } else {
            &mut self.hi
        };
        let old = std::mem::replace(end, (k, m));
        if old.1.eval.feasible {
            self.feasible_before = Some(old);
        }
    }
}

/// The next probe's lattice index, strictly inside the bracket: with two feasible values
/// known (the feasible end and the one it replaced), the value just on the feasible side of
/// the zero of their worst-slack secant (extrapolated from the feasible side, where the
/// binding constraint's slack is smooth; across the change a slack can jump), when that zero
/// lies inside; else [`secant_index`] of the two ends.
fn predicted_index(b: &LatticeBracket) -> Option<u64> {
    let (lo, hi) = (&b.lo, &b.hi);
    let feasible_hi = hi.1.eval.feasible;
    let end = if feasible_hi { hi } else { lo };
    let from_feasible = b.feasible_before.as_ref().and_then(|(k, s)| {
        let r = secant_root((end.0 as f64, &end.1), (*k as f64, s))?;
        let k = if feasible_hi { r.ceil() } else { r.floor() };
        (r > lo.0 as f64 && r < hi.0 as f64).then(|| (k as u64).clamp(lo.0 + 1, hi.0 - 1))
    });
    from_feasible.or_else(|| secant_index((lo.0, &lo.1), (hi.0, &hi.1)))
}

/// The lattice index strictly inside `lo`–`hi` nearest the zero of the worst relative slack's
/// secant, when both ends' slacks are finite and agree in sign with their feasibility.
fn secant_index((i, a): (u64, &Sample), (j, b): (u64, &Sample)) -> Option<u64> {
    let k = secant_root((i as f64, a), (j as f64, b))?;
    Some((k.round() as u64).clamp(i + 1, j - 1))
}

/// The answer of a search: its value, the sample there, the binding constraints, and
/// whether it is an end of the range.
struct Answer {
    value: Option<f64>,
    at: Option<Sample>,
    binding: Vec<String>,
    limited_by_range: bool,
}

/// Bisect the feasibility changes (every one with `full_report`, else only the one that
/// gives the answer): the crossings and the answer.
fn crossings_and_answer(
    line: &Line<'_>,
    samples: &[Sample],
    tolerance: f64,
    extreme: Extreme,
    full_report: bool,
    hint: Option<(f64, Lattice)>,
    budget: &mut Budget<'_>,
) -> Result<(Vec<Crossing>, Answer)> {
    let changes: Vec<usize> = (0..samples.len() - 1)
        .filter(|&i| samples[i].eval.feasible != samples[i + 1].eval.feasible)
        .collect();
    let key = match extreme {
        Extreme::Lowest => changes.iter().copied().find(|&i| samples[i + 1].eval.feasible),
        Extreme::Highest => changes.iter().rev().copied().find(|&i| samples[i].eval.feasible),
    };
    let end = match extreme {
        Extreme::Lowest => samples.first(),
        Extreme::Highest => samples.last(),
    }
    .filter(|s| s.eval.feasible);
    let mut crossings = Vec::new();
    let mut answer = Answer {
        value: end.map(|s| s.x),
        at: end.cloned(),
        binding: Vec::new(),
        limited_by_range: end.is_some(),
    };
    for &i in &changes {
        let wanted = Some(i) == key && end.is_none();
        if !(full_report || wanted) {
            continue;
        }
        let h = hint.filter(|_| wanted);
        let (c, feas) = bisect_change(line, &samples[i], &samples[i + 1], tolerance, h, budget)?;
        if wanted {
            answer.value = Some(feas.x);
            answer.binding = c.violated.clone();
            answer.at = Some(feas);
        }
        crossings.push(c);
    }
    Ok((crossings, answer))
}

/// What the next warm-started search flies first: both ends of every interval below the
/// lowest feasible sample (and of the one that reaches it) that the refinement closed to
/// `resolution` because its ends differ in feasibility or discrete state, in increasing order.
fn seeds(samples: &[Sample], resolution: f64) -> Vec<f64> {
    let upto = samples.iter().position(|s| s.eval.feasible).map_or(0, |f| f + 1);
    let mut out: Vec<f64> = Vec::new();
    for w in samples[..upto].windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let change = a.eval.feasible != b.eval.feasible || a.state != b.state;
        if change && b.x - a.x <= resolution {
            if out.last() != Some(&a.x) {
                out.push(a.x);
            }
            out.push(b.x);
        }
    }
    out
}

/// Worst relative slacks closer than this (relative to `1 + |slack|`) are a tie: far below
/// any difference a design decision rests on, and above the integration's rounding (the
/// default rtol 1e-6 moves a slack by about 1e-6·(1 + |slack|) at most, and much less in a
/// quasi-steady descent where every height lands at the same terminal velocity).
const SLACK_TIE: f64 = 1e-5;

/// The sample closest to feasibility, when none is feasible: the largest worst relative
/// slack, ties ([`SLACK_TIE`]) going to the wanted extreme (the lowest altitude, the latest
/// time), so that rounding noise on a flat slack does not pick an arbitrary value.
fn best_infeasible(samples: &[Sample], extreme: Extreme) -> Option<BestInfeasible> {
    if samples.iter().any(|s| s.eval.feasible) {
        return None;
    }
    let i = closest_to_feasible(samples.iter().map(|s| (s.x, s.eval.worst_slack)), extreme)?;
    let s = &samples[i];
    Some(BestInfeasible {
        value: s.x,
        worst_slack: s.eval.worst_slack,
        violated: s.eval.violated(),
        evaluation: s.eval.clone(),
    })
}

/// The index of the `(value, worst slack)` pair with the largest slack, ties
/// ([`SLACK_TIE`]) going to the wanted extreme of the value.
fn closest_to_feasible(points: impl Iterator<Item = (f64, f64)> + Clone, extreme: Extreme) -> Option<usize> {
    let top = points.clone().map(|p| p.1).max_by(f64::total_cmp)?;
    let tie = SLACK_TIE * (1.0 + top.abs());
    let near = points.enumerate().filter(|(_, p)| p.1 >= top - tie);
    let best = match extreme {
        Extreme::Lowest => near.min_by(|a, b| a.1 .0.total_cmp(&b.1 .0)),
        Extreme::Highest => near.max_by(|a, b| a.1 .0.total_cmp(&b.1 .0)),
    };
    best.map(|(i, _)| i)
}

fn scan_rows(line: &Line<'_>, samples: &[Sample]) -> Vec<ScanRow> {
    let kind = line.ev.constraints().impact_velocity;
    samples
        .iter()
        .map(|s| ScanRow {
            value: s.x,
            feasible: s.eval.feasible,
            impact_velocity: kind.of(&s.summary),
            peak_loads: s.summary.parachutes.iter().map(|p| p.peak_load).collect(),
            load_factor: s.summary.peak_load_factor,
            worst_slack: s.eval.worst_slack,
            violated: s.eval.violated(),
        })
        .collect()
}

/// Scan, bisect, and report.
pub(crate) fn search(
    line: &Line<'_>,
    range: (f64, f64),
    tolerance: f64,
    scan: &ScanOptions,
    extreme: Extreme,
    full_report: bool,
    warm: Option<&mut WarmStart>,
) -> Result<(SearchReport, Option<f64>)> {
    check_search(range, tolerance, scan)?;
    let mut budget = Budget {
        used: 0,
        limit: scan.max_flights,
        label: line.label,
    };
    let early_stop = !full_report && extreme == Extreme::Lowest;
    let warm_in = warm.as_deref().filter(|_| early_stop);
    let lattice = Lattice::new(range, scan.points, tolerance);
    let hint = warm_in.and_then(|w| w.answer).zip(lattice);
    // The flight at the scenario's own value (full report) runs beside the first round of the
    // scan that has an odd number of points, else beside the bisections (which leave a thread
    // free whenever a round flies one point).
    let scenario = line.ev.value(line.label, line.param);
    let mut side = match &scenario {
        Ok(v) if full_report => Side::Pending(*v),
        _ => Side::None,
    };
    let samples = scan_and_refine(line, range, scan, early_stop, warm_in, &mut side, &mut budget)?;
    let scenario_value = scenario?;
    let bisect = |budget: &mut Budget<'_>| {
        crossings_and_answer(line, &samples, tolerance, extreme, full_report, hint, budget)
    };
    let ((crossings, answer), at_scenario) = match side {
        Side::Pending(x) => {
            let (bisected, at) = rayon::join(|| bisect(&mut budget), || line.at(x));
            (bisected?, Some(at?.eval))
        }
        Side::Flown(at) => (bisect(&mut budget)?, Some(at?)),
        Side::None => (bisect(&mut budget)?, None),
    };
    if let Some(w) = warm {
        *w = WarmStart {
            seeds: seeds(&samples, scan.resolution),
            answer: answer.value,
        };
    }
    let flights = budget.used + usize::from(full_report);
    let margin = answer.value.map(|v| match extreme {
        Extreme::Lowest => scenario_value - v,
        Extreme::Highest => v - scenario_value,
    });
    let report = SearchReport {
        parameter: line.label.to_string(),
        unit: line.unit,
        extreme,
        range,
        tolerance,
        feasible: answer.value.is_some(),
        binding_constraint: answer.binding.first().cloned(),
        binding_constraints: answer.binding,
        limited_by_range: answer.limited_by_range,
        impact_velocity_kind: line.ev.constraints().impact_velocity,
        scenario_value,
        margin,
        at_scenario,
        crossings,
        scan: if full_report {
            scan_rows(line, &samples)
        } else {
            Vec::new()
        },
        flights,
        best_infeasible: best_infeasible(&samples, extreme),
        evaluation: answer.at.as_ref().map(|s| s.eval.clone()),
        summary: answer.at.map(|s| s.summary),
    };
    if full_report {
        // A full scan's samples (a flight summary each, 64 in the README's main job) take
        // about a sixth of the work after the flights to free: free them on the pool, beside
        // whatever the caller does with the report. Nothing waits for it.
        rayon::spawn(move || drop(samples));
    }
    Ok((report, answer.value))
}

fn check_search(range: (f64, f64), tolerance: f64, scan: &ScanOptions) -> Result<()> {
    if !(range.0.is_finite() && range.1.is_finite() && range.0 < range.1) {
        return Err(DesignError::bad_option(
            DesignOption::Range,
            format!(
                "{}..{}: the lower end must be below the upper end",
                range.0, range.1
            ),
        ));
    }
    if !(tolerance.is_finite() && tolerance > 0.0) {
        return Err(DesignError::bad_option(
            DesignOption::Tolerance,
            format!("must be positive, found {tolerance}"),
        ));
    }
    scan.check()
}

#[cfg(test)]
mod tests {
    use super::{closest_to_feasible, slack_allows_change, Extreme, SLACK_TIE};

    #[test]
    fn the_closest_infeasible_value_breaks_rounding_ties_toward_the_wanted_extreme() {
        // A flat slack (every height lands at the same terminal velocity) seen through
        // rounding noise of 1e-9: values 2, 3 and 4 tie; the lowest is the best minimum
        // altitude, the highest the best latest time. Value 5 is clearly closer only when
        // its slack beats the tie band.
        let flat = [
            (1.0, -2.0),
            (2.0, -1.0 - 1e-9),
            (3.0, -1.0),
            (4.0, -1.0 + 1e-9),
            (5.0, -3.0),
        ];
        assert_eq!(closest_to_feasible(flat.into_iter(), Extreme::Lowest), Some(1));
        assert_eq!(closest_to_feasible(flat.into_iter(), Extreme::Highest), Some(3));
        let beats = [(1.0, -1.0), (2.0, -1.0 + 3.0 * SLACK_TIE)];
        assert_eq!(closest_to_feasible(beats.into_iter(), Extreme::Lowest), Some(1));
        assert_eq!(closest_to_feasible(std::iter::empty(), Extreme::Lowest), None);
    }

    #[test]
    fn between_feasible_ends_one_row_that_can_reach_zero_is_a_change() {
        // Row 2 goes from 0.3 to 0.2 over an interval where it may change by 0.6 and back:
        // it can touch zero inside (0.3 + 0.2 < 0.6); row 1 is far from its limit.
        assert!(slack_allows_change(
            true,
            [(2.0, 2.0, 0.1), (0.3, 0.2, 0.6)].into_iter()
        ));
        assert!(!slack_allows_change(
            true,
            [(2.0, 2.0, 0.1), (0.3, 0.2, 0.4)].into_iter()
        ));
    }

    #[test]
    fn between_infeasible_ends_a_row_negative_throughout_rules_out_a_window() {
        // Row 1 is violated at both ends by 1 and can change by at most 1.5 across and back:
        // its largest value inside is (−1 − 1 + 1.5)/2 < 0, so no value inside is feasible,
        // whatever row 2 does (it crosses zero here).
        assert!(!slack_allows_change(
            false,
            [(-1.0, -1.0, 1.5), (-0.1, 0.1, 5.0)].into_iter()
        ));
        // Row 1 could reach zero (reach 2.5 > 2): a window is possible.
        assert!(slack_allows_change(
            false,
            [(-1.0, -1.0, 2.5), (-0.1, 0.1, 5.0)].into_iter()
        ));
        // Violated at one end only (the rows change places): possible.
        assert!(slack_allows_change(
            false,
            [(-1.0, 0.5, 0.0), (0.4, -0.2, 0.0)].into_iter()
        ));
        // A slack that is not a number rules nothing out.
        assert!(slack_allows_change(false, [(f64::NAN, -1.0, 0.0)].into_iter()));
    }
}

//! Interleaved timing rounds: the speed of one method against another,
//! measured side by side.
//!
//! On a shared virtual machine the speed of the host drifts by tens of
//! percent within a minute, so the ratio of two timings taken a minute apart
//! says as much about the drift as about the two methods. Here every round
//! times each contestant once (the best of a few repetitions inside its
//! worker), in an order rotated from round to round, and a speed ratio is the
//! median over the rounds of the ratio within one round, reported with its
//! range. A contestant that fails is dropped with its reason; a ratio is
//! never formed from a round in which either side has no time.

/// One thing to time: its name and a function returning one measurement in
/// seconds (or why there is none).
pub struct Contestant<'a> {
    /// The name it is reported under (a key of `workloads.W1`).
    pub name: String,
    /// One measurement, seconds.
    pub time: Box<dyn FnMut() -> Result<f64, String> + 'a>,
}

/// The times of the rounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Rounds {
    /// The contestants' names, in the order given.
    pub names: Vec<String>,
    /// `seconds[c][r]`: contestant c in round r (NaN where it has no time).
    pub seconds: Vec<Vec<f64>>,
    /// Why a contestant was dropped (None: it ran every round).
    pub dropped: Vec<Option<String>>,
    /// The order the contestants ran in, round by round (indices into
    /// `names`).
    pub order: Vec<Vec<usize>>,
}

/// Run `rounds` rounds over `contestants`. In round r the contestants run
/// in the order given, rotated left by r, so that no one always runs first
/// or right after the same neighbour. A measurement that fails, or is not a
/// finite positive number of seconds, drops its contestant for the rest of
/// the run, with the reason.
// (r indexes the second axis of `seconds`, contestant by contestant.)
#[allow(clippy::needless_range_loop)]
pub fn run_rounds(rounds: usize, contestants: &mut [Contestant]) -> Rounds {
    let n = contestants.len();
    let mut seconds = vec![vec![f64::NAN; rounds]; n];
    let mut dropped: Vec<Option<String>> = vec![None; n];
    let mut order = Vec::with_capacity(rounds);
    for r in 0..rounds {
        let this: Vec<usize> = (0..n).map(|k| (k + r) % n).collect();
        for &c in &this {
            if dropped[c].is_some() {
                continue;
            }
            match (contestants[c].time)() {
                Ok(t) if t.is_finite() && t > 0.0 => seconds[c][r] = t,
                Ok(t) => dropped[c] = Some(format!("round {}: a time of {t} s", r + 1)),
                Err(why) => dropped[c] = Some(format!("round {}: {why}", r + 1)),
            }
        }
        order.push(this);
    }
    Rounds {
        names: contestants.iter().map(|c| c.name.clone()).collect(),
        seconds,
        dropped,
        order,
    }
}

/// The speed of one contestant against another over the rounds.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedRatio {
    /// The median of the per-round ratios (of the two middle ones, their
    /// mean).
    pub median: f64,
    /// The smallest per-round ratio.
    pub min: f64,
    /// The largest per-round ratio.
    pub max: f64,
    /// time of b / time of a in each round where both have a time: above 1,
    /// a is faster.
    pub per_round: Vec<f64>,
}

impl Rounds {
    /// The times of the contestant called `name`.
    fn times(&self, name: &str) -> Option<&[f64]> {
        let c = self.names.iter().position(|x| x == name)?;
        Some(&self.seconds[c])
    }

    /// The speed of `a` against `b` (time of b over time of a, round by
    /// round); None when either is unknown or no round has both times.
    pub fn speed_ratio(&self, a: &str, b: &str) -> Option<SpeedRatio> {
        let (ta, tb) = (self.times(a)?, self.times(b)?);
        let per_round: Vec<f64> = ta
            .iter()
            .zip(tb)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, y)| y / x)
            .collect();
        if per_round.is_empty() {
            return None;
        }
        let mut s = per_round.clone();
        s.sort_by(f64::total_cmp);
        let m = s.len();
        let median = if m % 2 == 1 {
            s[m / 2]
        } else {
            0.5 * (s[m / 2 - 1] + s[m / 2])
        };
        Some(SpeedRatio {
            median,
            min: s[0],
            max: s[m - 1],
            per_round,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;

    /// A contestant whose times come from a list, logging when it runs.
    fn scripted<'a>(
        name: &str,
        times: Vec<Result<f64, String>>,
        log: &'a RefCell<Vec<String>>,
    ) -> Contestant<'a> {
        let name = name.to_string();
        let mut it = times.into_iter();
        let who = name.clone();
        Contestant {
            name,
            time: Box::new(move || {
                log.borrow_mut().push(who.clone());
                it.next().unwrap_or_else(|| Err("out of times".into()))
            }),
        }
    }

    /// The ratio is taken within each round, so a machine that slows down
    /// threefold between rounds leaves it unchanged: a at 1, 2, 3 s and b
    /// at 1.5, 3, 4.5 s is 1.5 in every round.
    #[test]
    fn drift_between_rounds_cancels_within_them() {
        let log = RefCell::new(Vec::new());
        let mut c = vec![
            scripted("a", vec![Ok(1.0), Ok(2.0), Ok(3.0)], &log),
            scripted("b", vec![Ok(1.5), Ok(3.0), Ok(4.5)], &log),
        ];
        let r = run_rounds(3, &mut c);
        let s = r.speed_ratio("a", "b").unwrap();
        assert_eq!(s.per_round, vec![1.5, 1.5, 1.5]);
        assert_eq!((s.median, s.min, s.max), (1.5, 1.5, 1.5));
        // b over a is the reciprocal.
        let t = r.speed_ratio("b", "a").unwrap();
        assert!((t.median - 1.0 / 1.5).abs() < 1e-15);
    }

    /// The order rotates: in round r the first to run is contestant r
    /// (mod the number of contestants).
    #[test]
    fn the_order_rotates_from_round_to_round() {
        let log = RefCell::new(Vec::new());
        let mut c = vec![
            scripted("a", vec![Ok(1.0); 3], &log),
            scripted("b", vec![Ok(1.0); 3], &log),
            scripted("c", vec![Ok(1.0); 3], &log),
        ];
        let r = run_rounds(3, &mut c);
        assert_eq!(r.order, vec![vec![0, 1, 2], vec![1, 2, 0], vec![2, 0, 1]]);
        let ran: Vec<String> = log.borrow().clone();
        assert_eq!(ran, ["a", "b", "c", "b", "c", "a", "c", "a", "b"]);
    }

    /// The median of an even number of rounds is the mean of the middle two,
    /// and the range is the smallest and largest round.
    #[test]
    fn median_and_range_of_the_rounds() {
        let log = RefCell::new(Vec::new());
        let mut c = vec![
            scripted("a", vec![Ok(1.0); 4], &log),
            scripted("b", vec![Ok(0.8), Ok(1.4), Ok(1.1), Ok(2.0)], &log),
        ];
        let s = run_rounds(4, &mut c).speed_ratio("a", "b").unwrap();
        assert!((s.median - 1.25).abs() < 1e-15, "{s:?}");
        assert_eq!((s.min, s.max), (0.8, 2.0));
    }

    /// A failure, a NaN or a zero time drops the contestant with the reason
    /// and its later rounds are not run; the ratio uses only the rounds where
    /// both sides have a time, and with none there is no ratio at all.
    #[test]
    fn a_failed_or_nonsensical_time_drops_the_contestant() {
        let log = RefCell::new(Vec::new());
        let mut c = vec![
            scripted("a", vec![Ok(1.0); 3], &log),
            scripted("b", vec![Ok(2.0), Err("gcc failed".into())], &log),
            scripted("c", vec![Ok(f64::NAN)], &log),
            scripted("d", vec![Ok(0.0)], &log),
        ];
        let r = run_rounds(3, &mut c);
        assert_eq!(r.dropped[0], None);
        assert_eq!(r.dropped[1].as_deref(), Some("round 2: gcc failed"));
        assert!(r.dropped[2].as_deref().unwrap().contains("NaN"));
        assert!(r.dropped[3].as_deref().unwrap().contains("0 s"));
        assert_eq!(log.borrow().iter().filter(|n| *n == "b").count(), 2);
        assert_eq!(log.borrow().iter().filter(|n| *n == "c").count(), 1);
        let s = r.speed_ratio("a", "b").unwrap();
        assert_eq!(s.per_round, vec![2.0]);
        assert_eq!(r.speed_ratio("a", "c"), None);
        assert_eq!(r.speed_ratio("a", "d"), None);
        assert_eq!(r.speed_ratio("a", "nobody"), None);
    }
}

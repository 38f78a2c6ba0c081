//! Bins of theta, as `studies::measure` makes them: the edges (quantiles
//! or equal widths), each bin's members, and the theta range that selects
//! the binned nodes. The law fit (`studies::law_fit`) rebins with the same
//! rule, so its bins are the report's.

/// How theta is divided into bins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Binning {
    /// The same number of points in every bin (quantiles of theta).
    EqualCount,
    /// Bins of the same width between the smallest and largest theta.
    EqualWidth,
}

/// The fewest nodes a bin is tested with: the in-bin quadratic of the
/// theta-alone test and one degree of freedom left.
const MIN_BIN: usize = 4;

/// The bins of `items` by their theta, as `measure` bins them: each
/// bin's edges [lo, hi) (the last closed) and its members, bins of fewer
/// than [`MIN_BIN`] left out.
pub(crate) fn bins_of<T>(
    items: &[T],
    theta: impl Fn(&T) -> f64,
    bins: usize,
    binning: Binning,
) -> Vec<([f64; 2], Vec<&T>)> {
    let mut sorted: Vec<f64> = items.iter().map(&theta).collect();
    sorted.sort_by(f64::total_cmp);
    if sorted.is_empty() {
        return Vec::new();
    }
    let e = edges(&sorted, bins, binning);
    (0..bins)
        .filter_map(|b| {
            let (lo, hi) = (e[b], e[b + 1]);
            let members: Vec<&T> = items
                .iter()
                .filter(|p| {
                    let t = theta(p);
                    t >= lo && (t < hi || (b + 1 == bins && t <= hi))
                })
                .collect();
            (members.len() >= MIN_BIN).then_some(([lo, hi], members))
        })
        .collect()
}

/// The thetas and the mean mu of each bin of `points` (theta, mu), binned
/// as `measure` bins them.
pub fn bin_means(points: &[(f64, f64)], bins: usize, binning: Binning) -> Vec<(Vec<f64>, f64)> {
    bins_of(points, |p| p.0, bins, binning)
        .into_iter()
        .map(|(_, m)| {
            let n = m.len() as f64;
            (
                m.iter().map(|p| p.0).collect(),
                m.iter().map(|p| p.1).sum::<f64>() / n,
            )
        })
        .collect()
}

/// Whether theta lies in the range of `MeasureOptions::theta_range`
/// (always, without one).
pub fn in_theta_range(range: Option<[f64; 2]>, theta: f64) -> bool {
    range.is_none_or(|[lo, hi]| (lo..=hi).contains(&theta))
}

/// Quantiles or equal widths of the sorted thetas: the bins' edges.
fn edges(sorted: &[f64], bins: usize, binning: Binning) -> Vec<f64> {
    let n = sorted.len();
    let (lo, hi) = (sorted[0], sorted[n - 1]);
    (0..=bins)
        .map(|i| match binning {
            Binning::EqualWidth => lo + (hi - lo) * i as f64 / bins as f64,
            Binning::EqualCount => {
                if i == bins {
                    hi
                } else {
                    sorted[i * n / bins]
                }
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_hold_each_theta_once_and_drop_small_ones() {
        let t: Vec<f64> = (0..40).map(|i| i as f64 / 39.0).collect();
        let b = bins_of(&t, |x| *x, 4, Binning::EqualCount);
        assert_eq!(b.len(), 4);
        assert_eq!(b.iter().map(|(_, m)| m.len()).sum::<usize>(), 40);
        assert!(b[3].1.contains(&&1.0), "the last bin is closed");
        // Ten bins of 40 points over equal widths of a skewed set: the
        // sparse bins (fewer than MIN_BIN) are left out.
        let skew: Vec<f64> = (0..40).map(|i| (i as f64 / 39.0).powi(4)).collect();
        let w = bins_of(&skew, |x| *x, 10, Binning::EqualWidth);
        assert!(w.len() < 10 && w.iter().all(|(_, m)| m.len() >= MIN_BIN));
        assert!(bin_means(&[], 3, Binning::EqualCount).is_empty());
        assert!(in_theta_range(None, 5.0) && !in_theta_range(Some([0.0, 1.0]), 1.5));
    }
}

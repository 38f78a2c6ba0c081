//! Time-block standard errors of the coarse-grained fields.
//!
//! Snapshots are summed into consecutive blocks; at most [`MAX_BLOCKS`]
//! blocks are kept (when one more is needed, neighbouring pairs merge and
//! the block length doubles), so memory does not grow with the number of
//! snapshots. A field's standard error is the delete-one jackknife over the
//! blocks (it handles the ratios, such as velocity = momentum / density, and
//! the gradients). Neighbouring snapshots are correlated; the block length
//! comes from Flyvbjerg and Petersen's blocking analysis: the blocks are
//! paired again and again down to [`MIN_BLOCKS`], and the level whose
//! errors are largest (the median over the nodes relative to the first
//! level's, averaged over the fields above rounding) is reported, since
//! correlation makes the errors grow with the block length until the
//! blocks outlast it. The errors are widened by Student's t for the number
//! of blocks ([`student_factor`]), so that +-2 std is a 95 % interval.
//! Calibration (tests/it/particles.rs): over 60 synthetic runs, 2 std
//! covered the truth at 96.5 % of the nodes for uncorrelated snapshots and
//! 92.5 % for snapshots correlated over about 19 (AR(1), 512 snapshots).

use crate::model::geometry::Geometry;
use crate::particles::fields::{evaluate, Field};
use crate::particles::kernel::Grid;

/// Errors below this fraction of a field's size are rounding, not noise.
const ROUNDING: f64 = 1e-10;

/// The most blocks kept while streaming.
pub const MAX_BLOCKS: usize = 64;
/// The fewest blocks an error is formed from when the snapshots allow.
pub const MIN_BLOCKS: usize = 8;

/// Whether the blocking analysis found block lengths beyond the
/// correlation time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Plateau {
    /// Doubling the blocks no longer changes the errors.
    Reached,
    /// The errors still grew at the longest blocks tried: they may be too
    /// small (a run shorter than a few correlation times).
    NotReached,
    /// Fewer than 2 * MIN_BLOCKS snapshots: the blocks are single snapshots,
    /// taken as uncorrelated without a test.
    Untested,
}

/// How the standard errors were formed.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct BlockErrors {
    /// Snapshots per block (the last block may hold up to twice as many).
    pub snapshots_per_block: usize,
    /// Number of blocks.
    pub blocks: usize,
    /// The blocking analysis' outcome.
    pub plateau: Plateau,
}

/// One block: its summed node sums and snapshot count.
#[derive(Clone, Debug)]
pub(crate) struct Block {
    sums: Vec<f64>,
    snapshots: usize,
}

/// The streaming accumulator of blocks.
pub(crate) struct TimeBlocks {
    per_block: usize,
    blocks: Vec<Block>,
    width: usize,
}

impl TimeBlocks {
    /// Blocks of `width` sums each.
    pub fn new(width: usize) -> TimeBlocks {
        TimeBlocks {
            per_block: 1,
            blocks: Vec::new(),
            width,
        }
    }

    /// The sums the next snapshot adds into.
    pub fn next_snapshot(&mut self) -> &mut [f64] {
        let full = self
            .blocks
            .last()
            .is_none_or(|b| b.snapshots >= self.per_block);
        if full {
            if self.blocks.len() == MAX_BLOCKS {
                self.blocks = merge_pairs(std::mem::take(&mut self.blocks));
                self.per_block *= 2;
            }
            if self
                .blocks
                .last()
                .is_none_or(|b| b.snapshots >= self.per_block)
            {
                self.blocks.push(Block {
                    sums: vec![0.0; self.width],
                    snapshots: 0,
                });
            }
        }
        let last = self.blocks.len() - 1;
        let b = &mut self.blocks[last];
        b.snapshots += 1;
        &mut b.sums
    }

    /// The snapshots seen.
    pub fn snapshots(&self) -> usize {
        self.blocks.iter().map(|b| b.snapshots).sum()
    }

    /// The blocks, a short last block merged into its predecessor.
    pub fn finish(mut self) -> Vec<Block> {
        let n = self.blocks.len();
        if n >= 2
            && 2 * self.blocks[n - 1].snapshots < self.per_block
            && let Some(last) = self.blocks.pop()
        {
            add(&mut self.blocks[n - 2], &last);
        }
        self.blocks
    }
}

fn add(into: &mut Block, b: &Block) {
    into.sums.iter_mut().zip(&b.sums).for_each(|(a, x)| *a += x);
    into.snapshots += b.snapshots;
}

/// Neighbouring pairs merged; an odd last block joins the last pair.
fn merge_pairs(blocks: Vec<Block>) -> Vec<Block> {
    let mut out: Vec<Block> = Vec::with_capacity(blocks.len() / 2 + 1);
    let odd = blocks.len() % 2 == 1 && blocks.len() > 1;
    let n = blocks.len();
    for (k, b) in blocks.into_iter().enumerate() {
        let join = k % 2 == 1 || (odd && k == n - 1);
        match out.last_mut() {
            Some(last) if join => add(last, &b),
            _ => out.push(b),
        }
    }
    out
}

/// The mean sums per snapshot of `blocks`, leaving out block `skip`.
pub(crate) fn mean_sums(blocks: &[Block], skip: Option<usize>) -> Vec<f64> {
    let width = blocks.first().map_or(0, |b| b.sums.len());
    let mut total = vec![0.0; width];
    let mut n = 0;
    for (k, b) in blocks.iter().enumerate() {
        if Some(k) == skip {
            continue;
        }
        total.iter_mut().zip(&b.sums).for_each(|(a, x)| *a += x);
        n += b.snapshots;
    }
    let scale = 1.0 / n.max(1) as f64;
    total.iter_mut().for_each(|a| *a *= scale);
    total
}

/// The delete-one jackknife standard error of every field at every node.
fn jackknife(blocks: &[Block], grid: &Grid, geometry: Geometry, fields: &[Field]) -> Vec<Vec<f64>> {
    let b = blocks.len();
    let reps: Vec<Vec<Vec<f64>>> = (0..b)
        .map(|k| evaluate(&mean_sums(blocks, Some(k)), grid, geometry, fields))
        .collect();
    let factor = (b as f64 - 1.0) / b as f64;
    (0..fields.len())
        .map(|f| {
            (0..grid.len())
                .map(|node| {
                    let mean = reps.iter().map(|r| r[f][node]).sum::<f64>() / b as f64;
                    let ss: f64 = reps.iter().map(|r| (r[f][node] - mean).powi(2)).sum();
                    (factor * ss).sqrt()
                })
                .collect()
        })
        .collect()
}

/// Student's t quantile over the normal one at 2 sigma (97.7 %) for
/// `blocks` - 1 degrees of freedom (Cornish-Fisher from 7 on, to 1e-3; tabulated below):
/// the factor that makes +-2 std a 95.4 % interval from `blocks` blocks.
pub fn student_factor(blocks: usize) -> f64 {
    // Below 7 degrees of freedom the expansion is off; the quantiles there
    // (scipy.stats.t.ppf(norm.cdf(2), nu) / 2 for nu = 1..6).
    const FEW: [f64; 6] = [6.983865, 2.263268, 1.653411, 1.434655, 1.324325, 1.258262];
    if let Some(f) = FEW.get(blocks.max(2) - 2) {
        return *f;
    }
    let nu = (blocks - 1) as f64;
    let z: f64 = 2.0;
    let t = z
        + (z.powi(3) + z) / (4.0 * nu)
        + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * nu * nu)
        + (3.0 * z.powi(7) + 19.0 * z.powi(5) + 17.0 * z.powi(3) - 15.0 * z) / (384.0 * nu.powi(3));
    t / z
}

/// The median of the finite positive values, or NaN.
fn median(v: &[f64]) -> f64 {
    let mut x: Vec<f64> = v
        .iter()
        .copied()
        .filter(|a| a.is_finite() && *a > 0.0)
        .collect();
    if x.is_empty() {
        return f64::NAN;
    }
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

/// The standard errors of `fields` (by field, then node) from the blocks,
/// with the blocking analysis; None with fewer than 2 snapshots. `values`
/// are the fields of all the blocks (`evaluate` of their mean sums).
///
/// The levels are the blocks as streamed and their successive pairings,
/// down to [`MIN_BLOCKS`] blocks. The level reported is the one whose
/// median error (over the nodes, relative to the first level's, averaged
/// over the fields) is largest: correlated snapshots make the errors grow
/// with the block length until the blocks are longer than the correlation
/// time, and the largest is the nearest to that plateau. The plateau is
/// reached when the last doubling grew the errors by less than their own
/// statistical uncertainty.
pub(crate) fn block_errors(
    blocks: Vec<Block>,
    values: &[Vec<f64>],
    grid: &Grid,
    geometry: Geometry,
    fields: &[Field],
) -> Option<(Vec<Vec<f64>>, BlockErrors)> {
    let snapshots: usize = blocks.iter().map(|b| b.snapshots).sum();
    if snapshots < 2 || blocks.len() < 2 {
        return None;
    }
    let per_block = |bs: &[Block]| bs.iter().map(|b| b.snapshots).min().unwrap_or(1);
    let mut first = jackknife(&blocks, grid, geometry, fields);
    if blocks.len() < 2 * MIN_BLOCKS {
        let widen = student_factor(blocks.len());
        first.iter_mut().flatten().for_each(|e| *e *= widen);
        let info = BlockErrors {
            snapshots_per_block: per_block(&blocks),
            blocks: blocks.len(),
            plateau: Plateau::Untested,
        };
        return Some((first, info));
    }
    // Fields whose errors are above rounding (a field that does not change
    // between snapshots, such as the density of grains that stay put, has
    // errors of 1e-17 that say nothing of the correlation time).
    let base: Vec<f64> = first
        .iter()
        .zip(values)
        .map(|(e, v)| {
            let (err, size) = (
                median(e),
                median(&v.iter().map(|x| x.abs()).collect::<Vec<_>>()),
            );
            if err > ROUNDING * size {
                err
            } else {
                f64::NAN
            }
        })
        .collect();
    let size = |errors: &[Vec<f64>]| {
        let ratios: Vec<f64> = errors
            .iter()
            .zip(&base)
            .map(|(e, b)| median(e) / b)
            .filter(|r| r.is_finite())
            .collect();
        ratios.iter().sum::<f64>() / ratios.len().max(1) as f64
    };
    let mut level = blocks;
    let mut best = (size(&first), first, per_block(&level), level.len());
    let mut last_size = best.0;
    let mut grew = f64::INFINITY;
    while level.len() >= 2 * MIN_BLOCKS {
        level = merge_pairs(level);
        let errors = jackknife(&level, grid, geometry, fields);
        let s = size(&errors);
        grew = s / last_size - 1.0;
        last_size = s;
        if s > best.0 {
            best = (s, errors, per_block(&level), level.len());
        }
    }
    let tolerance = 1.0 / (2.0 * (level.len() as f64 - 1.0)).sqrt();
    let widen = student_factor(best.3);
    best.1.iter_mut().flatten().for_each(|e| *e *= widen);
    let info = BlockErrors {
        snapshots_per_block: best.2,
        blocks: best.3,
        plateau: if grew < tolerance {
            Plateau::Reached
        } else {
            Plateau::NotReached
        },
    };
    Some((best.1, info))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Stream `n` snapshots whose single sum is the snapshot's index.
    fn stream(n: usize) -> Vec<Block> {
        let mut tb = TimeBlocks::new(1);
        for k in 0..n {
            tb.next_snapshot()[0] += k as f64;
        }
        assert_eq!(tb.snapshots(), n);
        tb.finish()
    }

    #[test]
    fn blocks_stay_few_consecutive_and_lose_no_snapshot() {
        for n in [1, 2, 7, 64, 65, 100, 128, 129, 200, 1000] {
            let b = stream(n);
            assert!(b.len() <= MAX_BLOCKS, "{n}: {} blocks", b.len());
            assert_eq!(b.iter().map(|x| x.snapshots).sum::<usize>(), n);
            // Consecutive: block k's sum is that of its own indices.
            let mut first = 0;
            for x in &b {
                let want: f64 = (first..first + x.snapshots).map(|k| k as f64).sum();
                assert_eq!(x.sums[0], want, "{n}");
                first += x.snapshots;
            }
            // Equal lengths, but for a longer last block (never a short one).
            let len = b[0].snapshots;
            assert!(b[..b.len() - 1].iter().all(|x| x.snapshots == len), "{n}");
            let last = b[b.len() - 1].snapshots;
            assert!(
                b.len() == 1 || (2 * last >= len && 2 * last < 3 * len),
                "{n}: {len} then {last}"
            );
        }
        // 100 snapshots: 64 would be exceeded, so pairs of 2 (50 blocks).
        assert_eq!(stream(100).len(), 50);
    }

    #[test]
    fn pairing_merges_neighbours_and_an_odd_last_joins_the_last_pair() {
        let blocks: Vec<Block> = (0..5)
            .map(|k| Block {
                sums: vec![k as f64],
                snapshots: 1,
            })
            .collect();
        let m = merge_pairs(blocks);
        assert_eq!(m.len(), 2);
        assert_eq!((m[0].sums[0], m[0].snapshots), (1.0, 2));
        assert_eq!((m[1].sums[0], m[1].snapshots), (9.0, 3));
    }

    #[test]
    fn the_student_factor_is_the_t_quantile_over_two_sigma() {
        // scipy.stats.t.ppf(norm.cdf(2), B - 1) / 2 for B = 8, 16, 64.
        for (b, want) in [(8, 1.2144026), (16, 1.0905813), (64, 1.0202328)] {
            assert!(
                (student_factor(b) - want).abs() < 1e-3,
                "{b}: {}",
                student_factor(b)
            );
        }
        assert!((student_factor(2) - 6.983865).abs() < 1e-6);
        assert!(student_factor(10_000) > 1.0 && student_factor(10_000) < 1.001);
    }
}

//! Particles in: continuum fields from a DEM run's own output.
//!
//! [`coarse_grain`] streams LAMMPS or LIGGGHTS text dumps (plain or
//! gzipped, [`dump`]) snapshot by snapshot onto a grid of the (h, z) plane,
//! averaging over the symmetry direction (y, or phi about an axis) and over
//! time, with a kernel ([`Kernel`]); the fields ([`Field`]) and their
//! time-block standard errors ([`blocks`]) come out as a table that `fit`,
//! `check`, `residual`, `balance` and `measure` read. Memory is the grid
//! times [`blocks::MAX_BLOCKS`], whatever the number of snapshots.

pub mod blocks;
pub mod dump;
pub mod fields;
pub mod kernel;

pub use blocks::{BlockErrors, Plateau};
pub use dump::{ColumnMap, DumpReader, Particle, Snapshot};
pub use fields::Field;
pub use kernel::{Axis, Grid, Kernel, Weights};

use crate::error::{Error, Result};
use crate::model::geometry::Geometry;
use crate::quantity::Quantity;
use fields::SUMS;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// What to coarse-grain onto: the scene, the grid, the kernel, the axis.
#[derive(Clone, Debug, PartialEq)]
pub struct CoarseGrainSpec {
    /// Planar (nodes (x, z), averaged over y, the flow direction) or
    /// axisymmetric (nodes (r, z), averaged over phi about the axis).
    pub geometry: Geometry,
    /// The nodes.
    pub grid: Grid,
    /// The kernel.
    pub kernel: Kernel,
    /// Lucy: cutoff radius; Gaussian: standard deviation; Bins: unused.
    pub width: f64,
    /// The axis (x0, y0), parallel to z (axisymmetric).
    pub axis: [f64; 2],
    /// Renamed dump columns.
    pub map: ColumnMap,
}

/// The coarse-grained fields and how they were formed.
#[derive(Clone, Debug)]
pub struct CoarseGrained {
    /// The scene.
    pub geometry: Geometry,
    /// The nodes.
    pub grid: Grid,
    /// The fields, in column order.
    pub fields: Vec<Field>,
    /// `values[f][node]`, node = i * nz + j (h index i, z index j).
    pub values: Vec<Vec<f64>>,
    /// The time-block standard errors, as `values` (None with one snapshot).
    pub errors: Option<Vec<Vec<f64>>>,
    /// How the errors were formed.
    pub blocks: Option<BlockErrors>,
    /// Snapshots averaged.
    pub snapshots: usize,
    /// Grains in the snapshots, summed.
    pub grains: usize,
    /// Whether the dumps had per-atom stress (else the stress is kinetic only).
    pub has_stress: bool,
    /// The first and last timestep.
    pub timesteps: [i64; 2],
    /// The kernel's correlation length ([`Weights::correlation_length`]):
    /// nodes closer than this have correlated errors.
    pub correlation_length: f64,
}

/// Adds snapshots one at a time.
pub struct CoarseGrainer {
    spec: CoarseGrainSpec,
    weights: Weights,
    blocks: blocks::TimeBlocks,
    grains: usize,
    has_stress: Option<bool>,
    timesteps: Option<[i64; 2]>,
}

impl CoarseGrainer {
    /// An empty accumulator for `spec`.
    pub fn new(spec: CoarseGrainSpec) -> Result<CoarseGrainer> {
        let weights = Weights::new(spec.kernel, spec.width)?;
        if spec.geometry == Geometry::Axisymmetric && spec.grid.h.lo < 0.0 {
            return Err(Error::OutOfRange {
                quantity: Quantity::GridR,
                value: spec.grid.h.lo,
                expected: "r >= 0 in the axisymmetric scene",
            });
        }
        let width = spec.grid.len() * SUMS;
        Ok(CoarseGrainer {
            spec,
            weights,
            blocks: blocks::TimeBlocks::new(width),
            grains: 0,
            has_stress: None,
            timesteps: None,
        })
    }

    /// Add one snapshot; `at` names it in errors.
    pub fn add(&mut self, snap: &Snapshot, at: &str) -> Result<()> {
        match self.has_stress {
            Some(h) if h != snap.has_stress => {
                return Err(Error::Malformed {
                    quantity: Quantity::Dump,
                    text: at.to_string(),
                    reason: "some snapshots have per-atom stress columns and others not".into(),
                })
            }
            _ => self.has_stress = Some(snap.has_stress),
        }
        let t = snap.timestep;
        self.timesteps = Some(self.timesteps.map_or([t, t], |[a, b]| [a.min(t), b.max(t)]));
        let spec = &self.spec;
        let (grid, geometry, weights) = (spec.grid, spec.geometry, self.weights);
        let b = &snap.box_bounds;
        let period = (geometry == Geometry::Planar && b.periodic[0]).then(|| b.length(0));
        let sums = self.blocks.next_snapshot();
        for p in &snap.particles {
            let Some((h, length, q)) = contributions(p, geometry, spec.axis, b.length(1)) else {
                continue;
            };
            weights.spread(
                &grid,
                geometry,
                [h, p.position[2]],
                length,
                period,
                |node, w| {
                    let s = &mut sums[node * SUMS..(node + 1) * SUMS];
                    s.iter_mut().zip(&q).for_each(|(a, x)| *a += w * x);
                },
            );
        }
        self.grains += snap.particles.len();
        Ok(())
    }

    /// The fields and their errors.
    pub fn finish(self) -> Result<CoarseGrained> {
        let snapshots = self.blocks.snapshots();
        let (Some(has_stress), Some(timesteps)) = (self.has_stress, self.timesteps) else {
            return Err(Error::Malformed {
                quantity: Quantity::Particles,
                text: "0 snapshots".into(),
                reason: "no snapshot to coarse-grain".into(),
            });
        };
        let (grid, geometry) = (self.spec.grid, self.spec.geometry);
        let fields = Field::all(geometry);
        let blocks = self.blocks.finish();
        let values = fields::evaluate(&blocks::mean_sums(&blocks, None), &grid, geometry, &fields);
        let (errors, info) = match blocks::block_errors(blocks, &values, &grid, geometry, &fields) {
            Some((e, i)) => (Some(e), Some(i)),
            None => (None, None),
        };
        Ok(CoarseGrained {
            geometry,
            grid,
            fields,
            values,
            errors,
            blocks: info,
            snapshots,
            grains: self.grains,
            has_stress,
            timesteps,
            correlation_length: self.weights.correlation_length(&grid),
        })
    }
}

/// A grain's h, the symmetry direction's length L there, and the quantities
/// it carries (m, V, V d, m v, m v v, sigma V, 1) in the scene's basis;
/// None for a grain exactly on the axis.
fn contributions(
    p: &Particle,
    geometry: Geometry,
    [x0, y0]: [f64; 2],
    box_y: f64,
) -> Option<(f64, f64, [f64; SUMS])> {
    let [x, y, _] = p.position;
    let (h, length, rot) = match geometry {
        Geometry::Planar => (x, box_y, [[1.0, 0.0], [0.0, 1.0]]),
        Geometry::Axisymmetric => {
            let (dx, dy) = (x - x0, y - y0);
            let r = dx.hypot(dy);
            if r == 0.0 {
                return None;
            }
            let (c, s) = (dx / r, dy / r);
            (r, 2.0 * std::f64::consts::PI * r, [[c, s], [-s, c]])
        }
    };
    let [vx, vy, vz] = p.velocity;
    let v = [
        rot[0][0] * vx + rot[0][1] * vy,
        rot[1][0] * vx + rot[1][1] * vy,
        vz,
    ];
    let t = rotate(&p.stress_volume, rot);
    let m = p.mass;
    let mut q = [0.0; SUMS];
    q[fields::MASS] = m;
    q[fields::VOLUME] = p.volume;
    q[fields::VOLUME_DIAMETER] = p.volume * p.diameter;
    for k in 0..3 {
        q[fields::MOMENTUM + k] = m * v[k];
    }
    for (k, (a, b)) in fields::PAIRS.iter().enumerate() {
        q[fields::MOMENTUM_FLUX + k] = m * v[*a] * v[*b];
        q[fields::CONTACT + k] = t[k];
    }
    q[fields::COUNT] = 1.0;
    Some((h, length, q))
}

/// The symmetric tensor t (xx, yy, zz, xy, xz, yz) in the basis whose
/// first two vectors are the rows of `rot` (a rotation about z).
fn rotate(t: &[f64; 6], rot: [[f64; 2]; 2]) -> [f64; 6] {
    let [xx, yy, zz, xy, xz, yz] = *t;
    let [[a, b], [c, d]] = rot;
    [
        a * a * xx + 2.0 * a * b * xy + b * b * yy,
        c * c * xx + 2.0 * c * d * xy + d * d * yy,
        zz,
        a * c * xx + (a * d + b * c) * xy + b * d * yy,
        a * xz + b * yz,
        c * xz + d * yz,
    ]
}

/// Open a dump, plain or gzipped (by its magic bytes), for reading.
pub fn open_dump(path: &Path, map: ColumnMap) -> Result<DumpReader<Box<dyn BufRead>>> {
    let io = |source| Error::Io {
        action: "read",
        path: path.to_path_buf(),
        source,
    };
    let mut file = BufReader::new(std::fs::File::open(path).map_err(io)?);
    let gz = file.fill_buf().map_err(io)?.starts_with(&[0x1f, 0x8b]);
    let input: Box<dyn BufRead> = if gz {
        Box::new(BufReader::new(gunzip(file)))
    } else {
        Box::new(file)
    };
    Ok(DumpReader::new(input, &path.display().to_string(), map))
}

fn gunzip(file: BufReader<std::fs::File>) -> Box<dyn Read> {
    Box::new(flate2::bufread::MultiGzDecoder::new(file))
}

/// The first `ITEM: TIMESTEP` value of a dump, without reading its atoms.
fn first_timestep(path: &Path) -> Result<Option<i64>> {
    let mut r = open_dump(path, ColumnMap::default())?;
    r.first_timestep()
}

/// Coarse-grain the snapshots of `files` in time order (the files sorted by
/// their first timestep, so that a shell's lexical order of `dump.*` does
/// not matter; the time blocks need consecutive snapshots); a timestep that
/// does not increase is an error that names the file. `progress(k, n)` is
/// called after file k of n.
pub fn coarse_grain(
    files: &[PathBuf],
    spec: &CoarseGrainSpec,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<CoarseGrained> {
    let mut cg = CoarseGrainer::new(spec.clone())?;
    let mut ordered: Vec<(i64, &PathBuf)> = Vec::with_capacity(files.len());
    for path in files {
        ordered.push((first_timestep(path)?.unwrap_or(i64::MIN), path));
    }
    ordered.sort_by_key(|(t, _)| *t);
    let mut last: Option<i64> = None;
    for (k, (_, path)) in ordered.into_iter().enumerate() {
        let mut reader = open_dump(path, spec.map.clone())?;
        let mut found = false;
        while let Some(snap) = reader.next_snapshot()? {
            if let Some(t) = last
                && snap.timestep <= t
            {
                return Err(Error::Malformed {
                    quantity: Quantity::Dump,
                    text: path.display().to_string(),
                    reason: format!(
                        "timestep {} comes after timestep {t}: a snapshot given twice, or files that overlap in time",
                        snap.timestep
                    ),
                });
            }
            last = Some(snap.timestep);
            cg.add(&snap, &path.display().to_string())?;
            found = true;
        }
        if !found {
            return Err(Error::Malformed {
                quantity: Quantity::Dump,
                text: path.display().to_string(),
                reason: "the file holds no snapshot (empty)".into(),
            });
        }
        progress(k + 1, files.len());
    }
    cg.finish()
}

/// Read `data` as a dump and coarse-grain every snapshot it holds onto a
/// small grid, in both scenes, ignoring errors: what the fuzz target
/// `dump` (fuzz/fuzz_targets) and its corpus replay run. Must not panic.
pub fn fuzz_dump(data: &[u8]) {
    for geometry in [Geometry::Planar, Geometry::Axisymmetric] {
        let Ok(grid) = Grid::new(
            Axis {
                lo: 0.0,
                hi: 2.0,
                n: 3,
            },
            Axis {
                lo: 0.0,
                hi: 2.0,
                n: 3,
            },
        ) else {
            return;
        };
        let spec = CoarseGrainSpec {
            geometry,
            grid,
            kernel: Kernel::Lucy,
            width: 1.0,
            axis: [0.0, 0.0],
            map: ColumnMap::default(),
        };
        let Ok(mut cg) = CoarseGrainer::new(spec) else {
            return;
        };
        let mut reader = DumpReader::new(data, "fuzz.dump", ColumnMap::default());
        while let Ok(Some(snap)) = reader.next_snapshot() {
            if cg.add(&snap, "fuzz.dump").is_err() {
                break;
            }
        }
        let _ = cg.finish();
    }
}

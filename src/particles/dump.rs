//! LAMMPS and LIGGGHTS text dumps (`dump custom`, plain or gzipped), read
//! one snapshot at a time.
//!
//! Layout, as LAMMPS' `dump` documentation gives it (LIGGGHTS writes the
//! same): every snapshot is a sequence of items
//!
//! ```text
//! ITEM: TIMESTEP
//! 1000
//! ITEM: NUMBER OF ATOMS
//! 6400
//! ITEM: BOX BOUNDS pp pp fm          (or: xy xz yz pp pp fm, three numbers a line)
//! -20 20
//! 0 10
//! 0 40
//! ITEM: ATOMS id type x y z vx vy vz diameter mass c_sa[1] ... c_sa[6]
//! 1 1 -19.4 0.6 0.8 ...
//! ```
//!
//! and a file holds one snapshot or several. Other items (`ITEM: UNITS`,
//! `ITEM: TIME`) are skipped. The columns are found by name in any order
//! ([`Columns`]); positions `x` (or unwrapped `xu`, or scaled `xs`, mapped
//! through the box), velocities `vx vy vz`, `mass`, `diameter` or `radius`,
//! and the six components of a per-atom stress compute `c_NAME[1..6]` in
//! LAMMPS' order xx, yy, zz, xy, xz, yz. LAMMPS' per-atom stress is stress
//! times volume with the sign of minus the pressure tensor (`compute
//! stress/atom`), so the compression-positive stress of a grain is
//! `-c_NAME[k]` divided by a volume; [`Particle::stress_volume`] holds it
//! with that sign already flipped.

use crate::error::{Error, Result};
use crate::quantity::Quantity;
use std::io::BufRead;

/// One grain of a snapshot: the quantities the coarse-graining uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    /// Position (x, y, z), in the dump's length unit.
    pub position: [f64; 3],
    /// Velocity (vx, vy, vz).
    pub velocity: [f64; 3],
    /// Mass.
    pub mass: f64,
    /// The grain's own volume, pi d^3 / 6.
    pub volume: f64,
    /// Diameter.
    pub diameter: f64,
    /// The contact stress times volume, compression-positive, in LAMMPS'
    /// order (xx, yy, zz, xy, xz, yz): minus the dump's per-atom stress;
    /// zero when the dump has no stress columns.
    pub stress_volume: [f64; 6],
}

/// The simulation box of a snapshot: bounds per direction and whether the
/// direction is periodic (`pp` in the bounds' flags).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxBounds {
    /// (lo, hi) for x, y, z.
    pub bounds: [[f64; 2]; 3],
    /// Periodic in x, y, z.
    pub periodic: [bool; 3],
}

impl BoxBounds {
    /// The box's length along direction `k` (0 = x, 1 = y, 2 = z).
    pub fn length(&self, k: usize) -> f64 {
        self.bounds[k][1] - self.bounds[k][0]
    }
}

/// One snapshot: its timestep, box and grains.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// The `ITEM: TIMESTEP` value.
    pub timestep: i64,
    /// The box.
    pub box_bounds: BoxBounds,
    /// The grains.
    pub particles: Vec<Particle>,
    /// Whether the dump carried per-atom stress columns.
    pub has_stress: bool,
}

/// Renamed columns: the quantity (`x`, `y`, `z`, `vx`, `vy`, `vz`, `mass`,
/// `diameter`, `radius`, or `stress` for the prefix of six stress columns,
/// e.g. `stress=c_foo` for `c_foo[1..6]`) and the dump's column name.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ColumnMap {
    /// (quantity, column) pairs.
    pub renames: Vec<(String, String)>,
}

const QUANTITIES: [&str; 10] = [
    "x", "y", "z", "vx", "vy", "vz", "mass", "diameter", "radius", "stress",
];

impl ColumnMap {
    /// Parse `QUANTITY=COLUMN` pairs; an unknown quantity is an error.
    pub fn parse(pairs: &[String]) -> Result<ColumnMap> {
        let mut renames = Vec::new();
        for p in pairs {
            let Some((q, c)) = p.split_once('=') else {
                return Err(malformed_map(p, "expected QUANTITY=COLUMN"));
            };
            let q = q.trim();
            if !QUANTITIES.contains(&q) {
                return Err(malformed_map(
                    p,
                    &format!(
                        "`{q}` is not a particle quantity; they are {}",
                        QUANTITIES.join(", ")
                    ),
                ));
            }
            renames.push((q.to_string(), c.trim().to_string()));
        }
        Ok(ColumnMap { renames })
    }

    fn name_of<'a>(&'a self, quantity: &'a str) -> &'a str {
        self.renames
            .iter()
            .rev()
            .find(|(q, _)| q == quantity)
            .map_or(quantity, |(_, c)| c.as_str())
    }
}

fn malformed_map(text: &str, reason: &str) -> Error {
    Error::Malformed {
        quantity: Quantity::ColumnMap,
        text: text.to_string(),
        reason: reason.to_string(),
    }
}

/// How a position is stored: plain or unwrapped coordinates, or scaled by
/// the box (`xs` = (x - lo) / (hi - lo)).
#[derive(Clone, Copy, Debug, PartialEq)]
enum PositionKind {
    Plain,
    Scaled,
}

/// The indices of the used quantities among an `ITEM: ATOMS` line's columns.
#[derive(Clone, Debug, PartialEq)]
pub struct Columns {
    names: Vec<String>,
    position: [usize; 3],
    kind: [PositionKind; 3],
    velocity: [usize; 3],
    mass: usize,
    /// Diameter column, and whether it holds the radius instead.
    size: (usize, bool),
    stress: Option<[usize; 6]>,
}

impl Columns {
    /// Find the quantities among `names` (the words after `ITEM: ATOMS`);
    /// `at` names the file and line in errors.
    pub fn find(names: &[&str], map: &ColumnMap, at: &str) -> Result<Columns> {
        let owned: Vec<String> = names.iter().map(|s| s.to_string()).collect();
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(dump_error(at, format!("the column `{n}` appears twice")));
            }
        }
        let pos = |n: &str| names.iter().position(|c| *c == n);
        let missing = |what: &str| {
            dump_error(
                at,
                format!(
                    "no column for {what}; the dump has: {} (rename with --map QUANTITY=COLUMN)",
                    names.join(" ")
                ),
            )
        };
        let mut position = [0; 3];
        let mut kind = [PositionKind::Plain; 3];
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            let given = map.name_of(axis);
            let found = pos(given)
                .map(|i| (i, PositionKind::Plain))
                .or_else(|| pos(&format!("{axis}u")).map(|i| (i, PositionKind::Plain)))
                .or_else(|| pos(&format!("{axis}s")).map(|i| (i, PositionKind::Scaled)))
                .or_else(|| pos(&format!("{axis}su")).map(|i| (i, PositionKind::Scaled)));
            (position[k], kind[k]) =
                found.ok_or_else(|| missing(&format!("the position {axis}")))?;
        }
        let mut velocity = [0; 3];
        for (k, v) in ["vx", "vy", "vz"].iter().enumerate() {
            velocity[k] =
                pos(map.name_of(v)).ok_or_else(|| missing(&format!("the velocity {v}")))?;
        }
        let mass = pos(map.name_of("mass")).ok_or_else(|| missing("the mass"))?;
        let size = match (pos(map.name_of("diameter")), pos(map.name_of("radius"))) {
            (Some(i), _) => (i, false),
            (None, Some(i)) => (i, true),
            _ => return Err(missing("the size (diameter or radius)")),
        };
        let stress = stress_columns(names, map, at)?;
        Ok(Columns {
            names: owned,
            position,
            kind,
            velocity,
            mass,
            size,
            stress,
        })
    }

    /// The number of columns of a row.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the column list is empty (never, for a found set).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// The six stress columns `PREFIX[1]` .. `PREFIX[6]`: the prefix mapped as
/// `stress`, else the one `c_*` compute with six components.
fn stress_columns(names: &[&str], map: &ColumnMap, at: &str) -> Result<Option<[usize; 6]>> {
    let given = map.renames.iter().rev().find(|(q, _)| q == "stress");
    let prefixes: Vec<String> = match given {
        Some((_, p)) => vec![p.clone()],
        None => {
            let mut ps: Vec<String> = names
                .iter()
                .filter(|n| n.starts_with("c_") && n.ends_with("[1]"))
                .map(|n| n[..n.len() - 3].to_string())
                .collect();
            ps.retain(|p| (1..=6).all(|k| names.contains(&format!("{p}[{k}]").as_str())));
            if ps.len() > 1 {
                return Err(dump_error(
                    at,
                    format!(
                        "several computes have six components ({}): name the stress with --map stress=PREFIX",
                        ps.join(", ")
                    ),
                ));
            }
            ps
        }
    };
    let Some(p) = prefixes.first() else {
        return Ok(None);
    };
    let mut idx = [0; 6];
    for (k, slot) in idx.iter_mut().enumerate() {
        let want = format!("{p}[{}]", k + 1);
        *slot = names.iter().position(|n| *n == want).ok_or_else(|| {
            dump_error(
                at,
                format!(
                    "no stress column `{want}`; the dump has: {}",
                    names.join(" ")
                ),
            )
        })?;
    }
    Ok(Some(idx))
}

fn dump_error(at: &str, reason: String) -> Error {
    Error::Malformed {
        quantity: Quantity::Dump,
        text: at.to_string(),
        reason,
    }
}

/// Reads the snapshots of one dump file in turn.
pub struct DumpReader<R: BufRead> {
    input: R,
    name: String,
    line: usize,
    buf: String,
    map: ColumnMap,
    columns: Option<Columns>,
    values: Vec<f64>,
}

impl<R: BufRead> DumpReader<R> {
    /// A reader of `input`; `name` names the file in errors; `map` renames
    /// columns.
    pub fn new(input: R, name: &str, map: ColumnMap) -> DumpReader<R> {
        DumpReader {
            input,
            name: name.to_string(),
            line: 0,
            buf: String::new(),
            map,
            columns: None,
            values: Vec::new(),
        }
    }

    fn at(&self) -> String {
        format!("{}:{}", self.name, self.line)
    }

    /// The next line, trimmed, or None at the end of the file.
    fn next_line(&mut self) -> Result<Option<&str>> {
        self.buf.clear();
        let n = self.input.read_line(&mut self.buf).map_err(|e| {
            dump_error(
                &format!("{}:{}", self.name, self.line + 1),
                format!(
                    "the file cannot be read past this line ({e}); a gzip stream cut short ends so"
                ),
            )
        })?;
        if n == 0 {
            return Ok(None);
        }
        self.line += 1;
        Ok(Some(self.buf.trim()))
    }

    fn expect_line(&mut self, what: &str) -> Result<String> {
        match self.next_line()? {
            Some(l) => Ok(l.to_string()),
            None => Err(dump_error(
                &self.at(),
                format!("the file ends where {what} was expected (a truncated dump)"),
            )),
        }
    }

    /// The next line as the value of an item: `what` (e.g. "the timestep")
    /// that must be `kind` (e.g. "an integer").
    fn item_value<T: std::str::FromStr>(&mut self, what: &str, kind: &str) -> Result<T> {
        let l = self.expect_line(what)?;
        l.parse::<T>()
            .map_err(|_| dump_error(&self.at(), format!("{what} `{}` is not {kind}", clip(&l))))
    }

    /// The value of the first `ITEM: TIMESTEP`, reading no further (None
    /// for a file without one). Consumes the reader's start.
    pub fn first_timestep(&mut self) -> Result<Option<i64>> {
        while let Some(l) = self.next_line()? {
            if l == "ITEM: TIMESTEP" {
                return self.item_value("the timestep", "an integer").map(Some);
            }
        }
        Ok(None)
    }

    /// The next snapshot, or None after the last.
    pub fn next_snapshot(&mut self) -> Result<Option<Snapshot>> {
        let first = loop {
            match self.next_line()? {
                None => return Ok(None),
                Some("") => continue,
                Some(l) => break l.to_string(),
            }
        };
        let mut item = first;
        let mut timestep = None;
        let mut count = None;
        let mut bounds = None;
        loop {
            let Some(what) = item.strip_prefix("ITEM:").map(str::trim) else {
                return Err(dump_error(
                    &self.at(),
                    format!(
                        "expected an `ITEM:` line, found `{}`: not a LAMMPS/LIGGGHTS text dump, or a snapshot with more rows than its NUMBER OF ATOMS",
                        clip(&item)
                    ),
                ));
            };
            if what == "TIMESTEP" {
                timestep = Some(self.item_value("the timestep", "an integer")?);
            } else if what == "NUMBER OF ATOMS" {
                count = Some(self.item_value("the number of atoms", "a count")?);
            } else if let Some(flags) = what.strip_prefix("BOX BOUNDS") {
                bounds = Some(self.read_box(flags)?);
            } else if let Some(cols) = what.strip_prefix("ATOMS") {
                let cols = cols.to_string();
                return self.read_atoms(&cols, timestep, count, bounds).map(Some);
            } else {
                // ITEM: UNITS, ITEM: TIME and others: one value line.
                self.expect_line(&format!("the value of ITEM: {what}"))?;
            }
            item = self.expect_line("the next ITEM line")?;
        }
    }

    fn read_box(&mut self, flags: &str) -> Result<BoxBounds> {
        let words: Vec<&str> = flags.split_whitespace().collect();
        let triclinic = words.first() == Some(&"xy");
        let pflags: Vec<&str> = if triclinic {
            words.iter().skip(3).copied().collect()
        } else {
            words.clone()
        };
        let mut periodic = [false; 3];
        for (k, f) in pflags.iter().take(3).enumerate() {
            periodic[k] = *f == "pp";
        }
        let mut b = [[0.0; 2]; 3];
        for (k, row) in b.iter_mut().enumerate() {
            let l = self.expect_line("a line of the box bounds")?;
            let nums: Vec<f64> = l
                .split_whitespace()
                .filter_map(|w| w.parse().ok())
                .collect();
            if nums.len() < 2 || !nums.iter().all(|v| v.is_finite()) {
                return Err(dump_error(
                    &self.at(),
                    format!("the box bounds `{}` are not two finite numbers", clip(&l)),
                ));
            }
            if nums[1] <= nums[0] {
                return Err(dump_error(
                    &self.at(),
                    format!(
                        "the box has zero or negative size along {} ([{}, {}])",
                        ["x", "y", "z"][k],
                        nums[0],
                        nums[1]
                    ),
                ));
            }
            *row = [nums[0], nums[1]];
        }
        Ok(BoxBounds {
            bounds: b,
            periodic,
        })
    }

    fn read_atoms(
        &mut self,
        cols: &str,
        timestep: Option<i64>,
        count: Option<usize>,
        bounds: Option<BoxBounds>,
    ) -> Result<Snapshot> {
        let at = self.at();
        let (Some(timestep), Some(count), Some(box_bounds)) = (timestep, count, bounds) else {
            return Err(dump_error(
                &at,
                "the ATOMS item comes before the snapshot's TIMESTEP, NUMBER OF ATOMS and BOX BOUNDS".into(),
            ));
        };
        let names: Vec<&str> = cols.split_whitespace().collect();
        match &self.columns {
            Some(c) if c.names.iter().map(String::as_str).eq(names.iter().copied()) => {}
            Some(c) => {
                return Err(dump_error(
                    &at,
                    format!(
                        "this snapshot's columns ({}) differ from the first snapshot's ({})",
                        names.join(" "),
                        c.names.join(" ")
                    ),
                ));
            }
            None => self.columns = Some(Columns::find(&names, &self.map, &at)?),
        }
        // A hostile count must not allocate: grow as rows arrive.
        let mut particles = Vec::with_capacity(count.min(1 << 16));
        for k in 0..count {
            let Some(l) = self.next_line()? else {
                return Err(dump_error(
                    &self.at(),
                    format!("the file ends after {k} of the snapshot's {count} atoms (timestep {timestep}): a truncated dump or a wrong NUMBER OF ATOMS"),
                ));
            };
            if l.starts_with("ITEM:") {
                return Err(dump_error(
                    &self.at(),
                    format!("a new ITEM after {k} of the snapshot's {count} atoms (timestep {timestep}): the NUMBER OF ATOMS does not match the rows"),
                ));
            }
            particles.push(self.parse_row(&box_bounds)?);
        }
        let has_stress = self.columns.as_ref().is_some_and(|c| c.stress.is_some());
        Ok(Snapshot {
            timestep,
            box_bounds,
            particles,
            has_stress,
        })
    }

    fn parse_row(&mut self, b: &BoxBounds) -> Result<Particle> {
        let Some(c) = self.columns.as_ref() else {
            return Err(dump_error(
                &self.at(),
                "a row before the column names".into(),
            ));
        };
        self.values.clear();
        for w in self.buf.split_ascii_whitespace() {
            self.values.push(w.parse::<f64>().unwrap_or(f64::NAN));
        }
        let (name, line) = (&self.name, self.line);
        let v = &self.values;
        if v.len() != c.len() {
            return Err(dump_error(
                &format!("{name}:{line}"),
                format!(
                    "{} fields where the ATOMS line has {} columns",
                    v.len(),
                    c.len()
                ),
            ));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(dump_error(
                &format!("{name}:{line}"),
                format!("the column `{}` is not a finite number", c.names[i]),
            ));
        }
        let mut position = [0.0; 3];
        for k in 0..3 {
            let x = v[c.position[k]];
            position[k] = match c.kind[k] {
                PositionKind::Plain => x,
                PositionKind::Scaled => b.bounds[k][0] + x * b.length(k),
            };
        }
        let (d, is_radius) = (v[c.size.0], c.size.1);
        let diameter = if is_radius { 2.0 * d } else { d };
        let mass = v[c.mass];
        if mass <= 0.0 || diameter <= 0.0 {
            return Err(dump_error(
                &format!("{name}:{line}"),
                format!("a grain with mass {mass} and diameter {diameter}: both must be positive"),
            ));
        }
        let mut stress_volume = [0.0; 6];
        if let Some(s) = c.stress {
            for k in 0..6 {
                stress_volume[k] = -v[s[k]];
            }
        }
        Ok(Particle {
            position,
            velocity: c.velocity.map(|i| v[i]),
            mass,
            volume: std::f64::consts::PI * diameter.powi(3) / 6.0,
            diameter,
            stress_volume,
        })
    }
}

fn clip(s: &str) -> String {
    if s.len() > 60 {
        let cut = (0..=60).rev().find(|&i| s.is_char_boundary(i)).unwrap_or(0);
        format!("{}...", &s[..cut])
    } else {
        s.to_string()
    }
}

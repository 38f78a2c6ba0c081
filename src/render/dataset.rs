//! One schema for gridded results: the node axes, every variable with its
//! long name, units and error bar, the per-node status, and the run's
//! provenance. The `.npz`, netCDF and VTK writers all take a
//! [`GridDataset`], so a field's name, unit and shape are written once.
//!
//! Units are strings in the UDUNITS style CF-1.8 asks for. Lengths are in
//! the data's unit: the symbol given by the user (`--length-unit mm`), or
//! `L` when none was given, which the global attribute `length_unit`
//! explains. Stresses of a law are in rho g times length (`rho_g L`),
//! residuals in rho g; coarse-grained fields are in the dump's units (`M`,
//! `T` its mass and time).

use crate::error::Undefined;
use crate::model::geometry::Geometry;

/// The unit symbols of a dataset.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Units {
    /// The length unit (e.g. `mm`), or `None` for "the data's unit".
    pub length: Option<String>,
}

impl Units {
    /// The length symbol: the given unit, or `L`.
    pub fn length_symbol(&self) -> &str {
        self.length.as_deref().unwrap_or("L")
    }

    /// `units` with every `L` token (with an optional power such as `L-3`)
    /// replaced by the length symbol: `"M L-3"` becomes `"M mm-3"`.
    pub fn render(&self, units: &str) -> String {
        units
            .split(' ')
            .map(|tok| match tok.strip_prefix('L') {
                Some(pow) if pow.is_empty() || pow.parse::<i32>().is_ok() => {
                    format!("{}{pow}", self.length_symbol())
                }
                _ => tok.to_string(),
            })
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// The global attribute that says what the length symbol stands for.
    pub fn length_attribute(&self) -> String {
        match &self.length {
            Some(u) => u.clone(),
            None => "L: the data's length unit (not named)".into(),
        }
    }
}

/// A node axis: its name (`x`, `r` or `z`) and node coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct GridAxis {
    /// The coordinate's name.
    pub name: &'static str,
    /// The node coordinates, increasing.
    pub nodes: Vec<f64>,
}

/// One variable on the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct GridVariable {
    /// The variable's name (`theta`, `kappa1`, `s_rz`, `theta_std`, ...).
    pub name: String,
    /// What it is, in words (CF `long_name`).
    pub long_name: String,
    /// Its units, already rendered ([`Units::render`]).
    pub units: String,
    /// Values at the nodes, h index first (node = i * nz + j); NaN where
    /// undefined.
    pub values: Vec<f64>,
    /// The name of its error bar's variable (CF `ancillary_variables`).
    pub error: Option<String>,
}

/// The status of every node: 0 where defined, else [`Undefined::code`].
#[derive(Clone, Debug, PartialEq)]
pub struct GridStatus {
    /// Codes, as the variables' values.
    pub codes: Vec<u8>,
}

impl GridStatus {
    /// The flag values and their meanings (CF `flag_values`,
    /// `flag_meanings`): `ok`, then [`Undefined::KINDS`].
    pub fn flags() -> (Vec<u8>, String) {
        let mut values = vec![0u8];
        let mut meanings = vec!["ok"];
        for (code, name) in Undefined::KINDS {
            values.push(code);
            meanings.push(name);
        }
        (values, meanings.join(" "))
    }
}

/// A gridded result with its metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct GridDataset {
    /// The scene.
    pub geometry: Geometry,
    /// The horizontal axis (`x` or `r`) and the vertical (`z`).
    pub axes: [GridAxis; 2],
    /// The variables, values first and their error bars after them.
    pub variables: Vec<GridVariable>,
    /// The per-node status, when some nodes can be undefined.
    pub status: Option<GridStatus>,
    /// The unit symbols.
    pub units: Units,
    /// A title: what was computed.
    pub title: String,
    /// The command that produced it (CF `history`).
    pub history: String,
    /// Further global attributes (name, text).
    pub attributes: Vec<(String, String)>,
}

impl GridDataset {
    /// A dataset on `axes` with no variables yet.
    pub fn new(geometry: Geometry, axes: [GridAxis; 2], units: Units, title: &str) -> Self {
        GridDataset {
            geometry,
            axes,
            variables: Vec::new(),
            status: None,
            units,
            title: title.to_string(),
            history: String::new(),
            attributes: Vec::new(),
        }
    }

    /// Nodes along (h, z).
    pub fn shape(&self) -> [usize; 2] {
        [self.axes[0].nodes.len(), self.axes[1].nodes.len()]
    }

    /// Add a variable; `units` in the symbols of [`Units::render`].
    pub fn push(&mut self, name: &str, long_name: &str, units: &str, values: Vec<f64>) {
        let units = self.units.render(units);
        self.variables.push(GridVariable {
            name: name.to_string(),
            long_name: long_name.to_string(),
            units,
            values,
            error: None,
        });
    }

    /// Add the standard error of the variable `of` (added before), in its
    /// units, and link the two.
    pub fn push_error(&mut self, of: &str, values: Vec<f64>) {
        let Some(k) = self.variables.iter().position(|v| v.name == of) else {
            return;
        };
        let name = format!("{of}_std");
        self.variables[k].error = Some(name.clone());
        let (long_name, units) = (
            format!("standard error of {}", self.variables[k].long_name),
            self.variables[k].units.clone(),
        );
        self.variables.push(GridVariable {
            name,
            long_name,
            units,
            values,
            error: None,
        });
    }

    /// The variable named `name`.
    pub fn variable(&self, name: &str) -> Option<&GridVariable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// Check that every variable has one value a node and the axes
    /// increase (what every writer relies on).
    pub fn validate(&self) -> crate::error::Result<()> {
        let [nh, nz] = self.shape();
        let bad =
            |reason: String| crate::error::Error::Invalid(format!("gridded output: {reason}"));
        for a in &self.axes {
            if a.nodes
                .windows(2)
                .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
            {
                return Err(bad(format!("the {} nodes do not increase", a.name)));
            }
        }
        for v in &self.variables {
            if v.values.len() != nh * nz {
                return Err(bad(format!(
                    "{} has {} values for {nh} x {nz} nodes",
                    v.name,
                    v.values.len()
                )));
            }
        }
        if let Some(s) = self.status.as_ref().filter(|s| s.codes.len() != nh * nz) {
            return Err(bad(format!("status has {} codes", s.codes.len())));
        }
        Ok(())
    }
}

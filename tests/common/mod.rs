//! Helpers shared by the integration tests.
#![allow(dead_code)]

use shearfree::expr::{Expr, Params};
use shearfree::foliation::FoliationSpec;
use shearfree::geometry::Geometry;
use shearfree::stress::FormulaStress;

/// A small deterministic generator (SplitMix64) for reproducible random points.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    /// Uniform in [a, b).
    pub fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

pub fn foliation(kind: &str, src: &str, g: Geometry) -> FoliationSpec {
    FoliationSpec::from_formula(kind, src, g, "A", &Params::new()).unwrap()
}

pub fn default_stress(g: Geometry) -> FormulaStress {
    FormulaStress::from_formulas(g, None, None, None, &Params::new()).unwrap()
}

pub fn expr(src: &str, vars: &[&str]) -> Expr {
    Expr::parse(src, vars, &Params::new()).unwrap()
}

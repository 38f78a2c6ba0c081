//! The application layer: what a front end (the command line, the scene
//! files, Python) asks for, as typed values, and the one place the rules
//! that turn it into a scene are applied.
//!
//! A front end reads its own syntax (flags, TOML keys, keyword arguments)
//! into a [`SceneSpec`] and calls [`SceneSpec::build`]; the scene and its
//! [`Note`]s come back, and the front end says the notes in its own words.
//! Errors name the quantity (`Error::quantity`), never a flag or a key.

mod scene;

pub use crate::model::foliation::OrientationMode;
pub use scene::{
    add_law_names, filling_height, parse_angle, FoliationSource, LawSpec, Note, Scene, SceneSpec,
    DEFAULT_HEIGHT, LAW_NAMES,
};

//! What a model behind an FMU declares of itself for the [`super::registry`]: its identifier,
//! the binary that carries it, what it is made from (the resource file), its documentation, how
//! to build its description and a running instance.

use crate::fmi2::info::ModelInfo;
use crate::fmi2::instance::Model;
use crate::plant::UncertaintyBox;
use crate::qft::design::Design;

/// The two shared libraries of the workspace that carry the models; an FMU packs its binary's
/// library under its own model identifier, and `fmi2Instantiate` picks the model by GUID.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Binary {
    /// `fmu-plant`: the actuator models.
    Plant,
    /// `fmu-controller`: the compensator and the reference source.
    Controller,
}

impl Binary {
    /// The library's name as cargo writes it, without a `lib` prefix or an extension
    /// (`fmu_plant`): the name `scripts/fmu-binaries` gives it for every platform.
    pub fn stem(self) -> &'static str {
        match self {
            Binary::Plant => "fmu_plant",
            Binary::Controller => "fmu_controller",
        }
    }
}

/// What an export's models are made from: the plant box (the actuator FMUs) and the design (the
/// controller).
#[derive(Debug, Clone, Copy)]
pub struct Sources<'a> {
    pub uncertainty: &'a UncertaintyBox,
    pub design: &'a Design,
}

/// What a model is made from, and the file under `resources/` that carries it into the FMU.
pub trait Source: Sized + 'static {
    /// The file under `resources/`; `None` for a model made from nothing.
    const FILE: Option<&'static str>;
    /// Reads the file's text (empty when [`Source::FILE`] is `None`).
    fn parse(text: &str) -> Result<Self, String>;
    /// The file's text, as [`Source::parse`] reads it.
    fn text(&self) -> String;
    /// This export's value.
    fn of<'a>(sources: &Sources<'a>) -> &'a Self;
}

impl Source for UncertaintyBox {
    const FILE: Option<&'static str> = Some("plant.toml");
    fn parse(text: &str) -> Result<Self, String> {
        UncertaintyBox::from_toml_str(text).map_err(|e| e.to_string())
    }
    fn text(&self) -> String {
        self.to_toml()
    }
    fn of<'a>(sources: &Sources<'a>) -> &'a Self {
        sources.uncertainty
    }
}

impl Source for Design {
    const FILE: Option<&'static str> = Some("design.json");
    fn parse(text: &str) -> Result<Self, String> {
        Design::from_json(text).map_err(|e| e.to_string())
    }
    fn text(&self) -> String {
        self.to_json()
    }
    fn of<'a>(sources: &Sources<'a>) -> &'a Self {
        sources.design
    }
}

/// Made from nothing (the reference source).
impl Source for () {
    const FILE: Option<&'static str> = None;
    fn parse(_: &str) -> Result<Self, String> {
        Ok(())
    }
    fn text(&self) -> String {
        String::new()
    }
    fn of<'a>(_: &Sources<'a>) -> &'a Self {
        &()
    }
}

/// A model behind an FMU: what the registry needs to know of it.
pub trait FmuModel: Model + Sized + 'static {
    /// What its description and behaviour are made from.
    type Source: Source;
    /// The model identifier (and model name): the FMU's file name and its binary's name in it.
    const IDENTIFIER: &'static str;
    /// The shared library that carries it.
    const BINARY: Binary;
    /// One line saying what the FMU is, its inputs and outputs with units.
    const SUMMARY: &'static str;
    /// What it computes, for its documentation: names every input, output and parameter.
    const EQUATIONS: &'static str;
    /// Its model description.
    fn info(source: &Self::Source) -> ModelInfo;
    /// A fresh instance for that description.
    fn new(source: &Self::Source) -> Self;
}

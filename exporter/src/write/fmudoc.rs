//! `documentation/index.html` of an FMU: what the model is, its equations, its variables with
//! units (from the same [`ModelInfo`] as `modelDescription.xml`), and the specs of the design it
//! was exported with.

use models::fmi2::info::ModelInfo;

use super::html::{escape, page};

/// Narrower than the report's: the page is prose and one table.
const STYLE: &str = "body{font-family:sans-serif;max-width:60em;margin:2em auto}td,th{border:1px solid #ccc;\
                     padding:2px 6px}table{border-collapse:collapse}pre{background:#f6f6f6;padding:1em}";

/// The page of the model `info`, whose equations (its registry entry's) are `equations`, exported
/// with a design made for `specs` (one line each, [`models::qft::specs::Specs::describe`]).
pub fn index_html(info: &ModelInfo, equations: &str, specs: &[String]) -> String {
    let specs: String = specs.iter().map(|line| format!("<li>{}</li>\n", escape(line))).collect();
    let mut rows = String::new();
    for (vr, v) in info.variables.iter().enumerate() {
        rows += &format!(
            "<tr><td>{}</td><td>{vr}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(&v.name),
            v.causality.as_str(),
            v.variability.as_str(),
            v.unit.map(escape).unwrap_or_default(),
            v.start.map(|s| format!("{s:e}")).unwrap_or_default(),
            escape(&v.description)
        );
    }
    let body = format!(
        "<h1>{name}</h1>\n<p>{description}</p>\n<p>FMI 2.0 co-simulation, made by hydraulic-qft. GUID {guid}.</p>\n\
         <h2>Equations</h2>\n<pre>{equations}</pre>\n<h2>Variables</h2>\n<table><tr><th>name</th><th>value reference</th>\
         <th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>\n{rows}</table>\n\
         <h2>Design specs</h2>\n<p>Exported with a design made for these specs (the design's report checks each \
         over the whole plant grid):</p>\n<ul>\n{specs}</ul>\n",
        name = escape(info.model_name),
        description = escape(&info.description),
        guid = info.guid(),
        equations = escape(equations),
    );
    page(info.model_name, STYLE, &body)
}

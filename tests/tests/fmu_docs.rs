//! Each exported FMU's `documentation/index.html` describes its own model: the equations it
//! shows name every input, output and parameter of that FMU's `modelDescription.xml` (arrays by
//! their name without the index) and no variable of another FMU that this one lacks (names of
//! two characters or more: one-letter names such as `F` stand for signals in every model), and
//! the page lists every variable with its value reference.

use std::collections::BTreeSet;

use e2e::ALL_FMUS;
use e2e::host::{Fmu, unpacked};

/// The text of the page's `<pre>` block (the equations), with the HTML escapes undone.
fn equations(page: &str) -> String {
    let start =
        page.find("<h2>Equations</h2>\n<pre>").expect("an Equations section") + "<h2>Equations</h2>\n<pre>".len();
    let end = start + page[start..].find("</pre>").expect("the end of the equations");
    page[start..end].replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&amp;", "&")
}

/// Whether `name` stands in `text` as a whole identifier (not inside a longer one).
fn names(text: &str, name: &str) -> bool {
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    text.match_indices(name).any(|(i, _)| {
        let before = text[..i].chars().next_back();
        let after = text[i + name.len()..].chars().next();
        !before.is_some_and(ident) && !after.is_some_and(ident)
    })
}

/// The names of the inputs, outputs and parameters of an FMU, arrays by their base name.
fn variable_names(fmu: &Fmu) -> BTreeSet<String> {
    fmu.variables()
        .iter()
        .filter(|v| ["input", "output", "parameter", "calculatedParameter"].contains(&v.causality.as_str()))
        .map(|v| v.name.split('[').next().unwrap().to_string())
        .collect()
}

#[test]
fn each_fmu_documents_its_own_equations_and_variables() {
    let fmus: Vec<(&str, Fmu)> = ALL_FMUS.iter().map(|&name| (name, Fmu::load(&unpacked(name)).unwrap())).collect();
    let everyone: BTreeSet<String> = fmus.iter().flat_map(|(_, fmu)| variable_names(fmu)).collect();
    // Every FMU checked before failing, so that the message names each one at fault.
    let mut faults = Vec::new();
    for (name, fmu) in &fmus {
        let page = std::fs::read_to_string(fmu.dir.join("documentation/index.html")).unwrap();
        assert!(page.contains(&format!("<h1>{name}</h1>")), "{name}: the page's title");
        for v in fmu.variables() {
            assert!(page.contains(&format!("<td>{}</td><td>{}</td>", v.name, v.vr)), "{name}: row of {}", v.name);
        }
        let eq = equations(&page);
        let own = variable_names(fmu);
        let missing: Vec<&String> = own.iter().filter(|n| !names(&eq, n)).collect();
        let foreign: Vec<&String> =
            everyone.difference(&own).filter(|n| n.chars().count() >= 2 && names(&eq, n)).collect();
        if !missing.is_empty() || !foreign.is_empty() {
            faults.push(format!(
                "{name}: its documentation's equations do not name {missing:?} and name other FMUs' {foreign:?}:\n{eq}"
            ));
        }
    }
    assert!(faults.is_empty(), "{}", faults.join("\n\n"));
}

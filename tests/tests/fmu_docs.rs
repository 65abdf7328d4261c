//! Each exported FMU's `documentation/index.html` describes its own model: the equations it
//! shows name every input, output and parameter of that FMU's `modelDescription.xml` (arrays by
//! their name without the index), and the page lists every variable with its value reference.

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

#[test]
fn each_fmu_documents_its_own_equations_and_variables() {
    // Every FMU checked before failing, so that the message names each one at fault.
    let mut faults = Vec::new();
    for name in ALL_FMUS {
        let dir = unpacked(name);
        let fmu = Fmu::load(&dir).unwrap();
        let page = std::fs::read_to_string(dir.join("documentation/index.html")).unwrap();
        assert!(page.contains(&format!("<h1>{name}</h1>")), "{name}: the page's title");
        let eq = equations(&page);
        let mut missing = Vec::new();
        for v in fmu.variables() {
            let base = v.name.split('[').next().unwrap();
            if ["input", "output", "parameter", "calculatedParameter"].contains(&v.causality.as_str())
                && !names(&eq, base)
            {
                missing.push(base.to_string());
            }
            assert!(page.contains(&format!("<td>{}</td><td>{}</td>", v.name, v.vr)), "{name}: row of {}", v.name);
        }
        missing.dedup();
        if !missing.is_empty() {
            faults.push(format!("{name}: its documentation's equations do not name {missing:?}:\n{eq}"));
        }
    }
    assert!(faults.is_empty(), "{}", faults.join("\n\n"));
}

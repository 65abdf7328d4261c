//! `documentation/index.html` of an FMU: what the model is, its equations, and its variables
//! with units, from the same [`ModelInfo`] as `modelDescription.xml`.

use models::fmi2::info::ModelInfo;

use super::html::{escape, page};

/// Narrower than the report's: the page is prose and one table.
const STYLE: &str = "body{font-family:sans-serif;max-width:60em;margin:2em auto}td,th{border:1px solid #ccc;\
                     padding:2px 6px}table{border-collapse:collapse}pre{background:#f6f6f6;padding:1em}";

fn equations(model_identifier: &str) -> &'static str {
    match model_identifier {
        "ActuatorLinear" => {
            "G(s) = F(s)/V(s) = ksp/(tau s + 1) * Ks ke (Ai + Ao) / ((Kp + C s)(ma s^2 + d s + ke) + (Ai^2 + Ao^2) s)\n\
             x = F / ke\n\n\
             Realised in controllable canonical state space and integrated exactly over each communication\n\
             step with V held (zero-order hold): results do not depend on the step size."
        }
        "ActuatorNonlinear" => {
            "tau xsp' = ksp sat(V) - xsp                      sat: clamp to [-V_max, V_max]\n\
             xe = dead-zone(xsp, xdb)\n\
             extension (xe >= 0):  qi = kv xe r(Ps - Pi),  qo = kv xe r(Po - Pr)\n\
             retraction (xe < 0):  qi = kv xe r(Pi - Pr),  qo = kv xe r(Ps - Po)     kv = Cd w sqrt(2/rho)\n\
             leakage: kl (Ps - Pi) - kl (Pi - Pr) into i,  kl (Po - Pr) - kl (Ps - Po) out of o\n\
             Vi = V0 + Ai (x - x0),  Vo = V0 - Ao (x - x0)\n\
             Pi' = beta/Vi (qi - Ai v),  Po' = beta/Vo (Ao v - qo),   pressures kept in [p_min, p_max]\n\
             ma v' = Ai Pi - Ao Po - d v - ke x,  x' = v\n\
             F = ke x - F0,  F_contact = ke x\n\n\
             w = Ks/(Cd sqrt((Ps - Pr)/rho)), kl = Kp/2, V0 = C beta: the linearisation at the operating point\n\
             (valve at null, Pi = Po = (Ps + Pr)/2) is exactly G(s). Integrated by Dormand-Prince 5(4) with\n\
             error control inside each communication step."
        }
        _ => {
            "u = sat(K(s) (F(s) r - y)),  sat: clamp to [u_min, u_max]\n\
             K(s) = (K_num[1] s^n + ... + K_num[n+1]) / (K_den[1] s^m + ... + K_den[m+1]), F(s) likewise\n\n\
             Ts = 0: integrated exactly over each step with r and y held.  Ts > 0: sampled every Ts, u held.\n\
             Anti-windup: while u is saturated, K's states do not move further into saturation.\n\
             u depends directly on r and y: it follows the inputs as soon as they are set."
        }
    }
}

/// The page.
pub fn index_html(info: &ModelInfo) -> String {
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
         <th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>\n{rows}</table>\n",
        name = escape(info.model_name),
        description = escape(&info.description),
        guid = info.guid(),
        equations = escape(equations(info.model_identifier)),
    );
    page(info.model_name, STYLE, &body)
}

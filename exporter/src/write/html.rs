//! What the HTML pages share (the report, the campaign page, an FMU's documentation): escaping,
//! and the frame of a self-contained page.

/// The style of the pages of figures (the report and the campaign page): tables of right-aligned
/// figures, verdicts in colour, the plots one below the other.
pub const FIGURES_STYLE: &str = "body{font-family:sans-serif;max-width:70em;margin:1em auto;padding:0 1em}\
                         table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:2px 6px;\
                         text-align:right}.ok{color:#176d22}.bad{color:#b00020}svg{display:block;margin:1em 0}";

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A self-contained HTML page: the doctype, a head with `title` and `style`, and `body`.
pub fn page(title: &str, style: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n\
         <style>{style}</style></head><body>\n{body}</body></html>\n",
        escape(title)
    )
}

//! What the HTML pages share (the report, the campaign page, an FMU's documentation): escaping,
//! and the frame of a self-contained page.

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

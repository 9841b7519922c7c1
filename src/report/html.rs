//! A tiny document model written as both Markdown and self-contained HTML
//! (images referenced by relative path, no scripts, opens offline).

/// One block of the report.
#[derive(Debug, Clone)]
pub enum Block {
    H1(String),
    H2(String),
    P(String),
    /// stem of an SVG/PNG pair, caption
    Figure(String, String),
    /// header, rows
    Table(Vec<String>, Vec<Vec<String>>),
    List(Vec<String>),
    /// a PNG (path relative to the report), caption
    Image(String, String),
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Markdown text.
pub fn markdown(blocks: &[Block]) -> String {
    let mut s = String::new();
    for b in blocks {
        match b {
            Block::H1(t) => s.push_str(&format!("# {t}\n\n")),
            Block::H2(t) => s.push_str(&format!("## {t}\n\n")),
            Block::P(t) => s.push_str(&format!("{t}\n\n")),
            Block::Figure(stem, cap) => s.push_str(&format!("![{cap}]({stem}.svg)\n\n*{cap}* ([PNG]({stem}.png))\n\n")),
            Block::Table(h, rows) => {
                s.push_str(&format!("| {} |\n|{}\n", h.join(" | "), "---|".repeat(h.len())));
                for r in rows {
                    s.push_str(&format!("| {} |\n", r.join(" | ")));
                }
                s.push('\n');
            }
            Block::List(items) => {
                for i in items {
                    s.push_str(&format!("- {i}\n"));
                }
                s.push('\n');
            }
            Block::Image(path, cap) => s.push_str(&format!("![{cap}]({path})\n\n*{cap}*\n\n")),
        }
    }
    s
}

/// Standalone HTML.
pub fn html(title: &str, blocks: &[Block]) -> String {
    let mut s = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n<style>\
body{{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222}}\
table{{border-collapse:collapse;margin:1em 0;font-size:90%}}td,th{{border:1px solid #bbb;padding:3px 8px;text-align:left}}\
th{{background:#eee}}figure{{margin:1.5em 0}}img{{max-width:100%;border:1px solid #ddd}}figcaption{{font-style:italic;color:#444}}\
</style></head><body>\n",
        esc(title)
    );
    for b in blocks {
        match b {
            Block::H1(t) => s.push_str(&format!("<h1>{}</h1>\n", esc(t))),
            Block::H2(t) => s.push_str(&format!("<h2>{}</h2>\n", esc(t))),
            Block::P(t) => s.push_str(&format!("<p>{}</p>\n", esc(t))),
            Block::Figure(stem, cap) => s.push_str(&format!(
                "<figure><img src=\"{stem}.svg\" alt=\"{c}\"><figcaption>{c} (<a href=\"{stem}.png\">PNG</a>)</figcaption></figure>\n",
                c = esc(cap)
            )),
            Block::Table(h, rows) => {
                s.push_str("<table><tr>");
                for c in h {
                    s.push_str(&format!("<th>{}</th>", esc(c)));
                }
                s.push_str("</tr>\n");
                for r in rows {
                    s.push_str("<tr>");
                    for c in r {
                        s.push_str(&format!("<td>{}</td>", esc(c)));
                    }
                    s.push_str("</tr>\n");
                }
                s.push_str("</table>\n");
            }
            Block::List(items) => {
                s.push_str("<ul>");
                for i in items {
                    s.push_str(&format!("<li>{}</li>", esc(i)));
                }
                s.push_str("</ul>\n");
            }
            Block::Image(path, cap) => s.push_str(&format!(
                "<figure><img src=\"{path}\" alt=\"{c}\"><figcaption>{c}</figcaption></figure>\n",
                c = esc(cap)
            )),
        }
    }
    s.push_str("</body></html>\n");
    s
}

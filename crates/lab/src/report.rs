//! A small document model that renders to Markdown and to a self-contained HTML page.
//!
//! Reports are built once as a list of [`Block`]s and written twice: `report.md` links its
//! figures (SVG files next to it), `report.html` inlines the same SVGs so the page can be
//! mailed or archived as one file.

use crate::error::{Context, Result};
use safeswim_core::io::write_atomic;
use std::fmt::Write as _;
use std::path::Path;

/// One block of a report.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// A heading of level 1–4.
    Heading(u8, String),
    /// A paragraph of plain text (inline `code` in backticks is kept).
    Para(String),
    /// A bulleted list.
    List(Vec<String>),
    /// A table with a header row.
    Table {
        /// Column names.
        header: Vec<String>,
        /// Rows, each as long as the header.
        rows: Vec<Vec<String>>,
    },
    /// An SVG figure stored at `file` (relative to the report) with a caption.
    Figure {
        /// File name relative to the report's directory.
        file: String,
        /// Caption.
        caption: String,
    },
}

/// The page's own check, for headless browsers (`chromium --headless --dump-dom`): once loaded it
/// appends a hidden `<pre id="selfcheck">` with the number of figures, how many of them drew an
/// SVG of non-zero size, how many did not (and broken images), and the page's scroll width
/// against the window's, so a test can read whether everything rendered and nothing overflows.
const SELF_CHECK: &str = r#"<script>
window.addEventListener("load", function () {
  var figures = document.querySelectorAll("figure"), drawn = 0, broken = 0;
  figures.forEach(function (f) {
    var g = f.querySelector("svg"), r = g && g.getBoundingClientRect();
    if (r && r.width > 0 && r.height > 0) { drawn++; } else { broken++; }
  });
  document.querySelectorAll("img").forEach(function (i) { if (!(i.complete && i.naturalWidth > 0)) { broken++; } });
  var e = document.createElement("pre");
  e.id = "selfcheck";
  e.hidden = true;
  e.textContent = JSON.stringify({ figures: figures.length, drawn: drawn, broken: broken,
    scrollWidth: document.documentElement.scrollWidth, innerWidth: window.innerWidth });
  document.body.appendChild(e);
});
</script>
"#;

/// A report: a title and its blocks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Document {
    /// Title (the page's `<title>` and first heading).
    pub title: String,
    /// Contents in order.
    pub blocks: Vec<Block>,
}

fn md_cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn html_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

/// Escapes text and turns `code` spans and **bold** spans into their HTML elements.
fn html_inline(s: &str) -> String {
    let escaped = html_escape(s);
    let mut out = String::with_capacity(escaped.len());
    let mut code = false;
    for (i, part) in escaped.split('`').enumerate() {
        if i > 0 {
            out.push_str(if code { "</code>" } else { "<code>" });
            code = !code;
        }
        if code {
            out.push_str(part);
        } else {
            let mut bold = false;
            for (j, piece) in part.split("**").enumerate() {
                if j > 0 {
                    out.push_str(if bold { "</strong>" } else { "<strong>" });
                    bold = !bold;
                }
                out.push_str(piece);
            }
            if bold {
                out.push_str("</strong>");
            }
        }
    }
    if code {
        out.push_str("</code>");
    }
    out
}

impl Document {
    /// An empty document.
    pub fn new(title: impl Into<String>) -> Self {
        Document { title: title.into(), blocks: Vec::new() }
    }

    /// Appends a block.
    pub fn push(&mut self, b: Block) {
        self.blocks.push(b);
    }

    /// The document as Markdown.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("# {}\n\n", self.title);
        for b in &self.blocks {
            match b {
                Block::Heading(level, text) => {
                    let _ = writeln!(s, "{} {text}\n", "#".repeat((*level).clamp(1, 4) as usize));
                }
                Block::Para(text) => {
                    let _ = writeln!(s, "{text}\n");
                }
                Block::List(items) => {
                    for i in items {
                        let _ = writeln!(s, "- {i}");
                    }
                    s.push('\n');
                }
                Block::Table { header, rows } => {
                    let _ = writeln!(s, "| {} |", header.iter().map(|h| md_cell(h)).collect::<Vec<_>>().join(" | "));
                    let _ = writeln!(s, "|{}|", vec!["---"; header.len()].join("|"));
                    for r in rows {
                        let _ = writeln!(s, "| {} |", r.iter().map(|c| md_cell(c)).collect::<Vec<_>>().join(" | "));
                    }
                    s.push('\n');
                }
                Block::Figure { file, caption } => {
                    let _ = writeln!(s, "![{}]({file})\n\n*{caption}*\n", md_cell(caption));
                }
            }
        }
        s
    }

    /// The document as one HTML page; figures are read from `dir` and inlined (a missing figure
    /// becomes a note, not an error).
    pub fn to_html(&self, dir: &Path) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n\
             body {{ font-family: system-ui, sans-serif; max-width: 1050px; margin: 2em auto; padding: 0 1em; \
             color: #222; line-height: 1.45; }}\n\
             table {{ border-collapse: collapse; margin: 1em 0; display: block; overflow-x: auto; }}\n\
             th, td {{ border: 1px solid #bbb; padding: 0.3em 0.6em; text-align: left; }}\n\
             th {{ background: #f0f0f0; }}\n\
             figure {{ margin: 1.5em 0; }} figure svg {{ max-width: 100%; height: auto; }}\n\
             figcaption {{ font-style: italic; color: #555; }}\n\
             code {{ background: #f4f4f4; padding: 0 0.2em; }}\n\
             </style>\n</head>\n<body>\n<h1>{}</h1>\n",
            html_escape(&self.title),
            html_escape(&self.title)
        );
        for b in &self.blocks {
            match b {
                Block::Heading(level, text) => {
                    let l = (*level).clamp(1, 4) + 1;
                    let _ = writeln!(s, "<h{l}>{}</h{l}>", html_inline(text));
                }
                Block::Para(text) => {
                    let _ = writeln!(s, "<p>{}</p>", html_inline(text));
                }
                Block::List(items) => {
                    s.push_str("<ul>\n");
                    for i in items {
                        let _ = writeln!(s, "<li>{}</li>", html_inline(i));
                    }
                    s.push_str("</ul>\n");
                }
                Block::Table { header, rows } => {
                    s.push_str("<table>\n<tr>");
                    for h in header {
                        let _ = write!(s, "<th>{}</th>", html_inline(h));
                    }
                    s.push_str("</tr>\n");
                    for r in rows {
                        s.push_str("<tr>");
                        for c in r {
                            let _ = write!(s, "<td>{}</td>", html_inline(c));
                        }
                        s.push_str("</tr>\n");
                    }
                    s.push_str("</table>\n");
                }
                Block::Figure { file, caption } => {
                    let svg = std::fs::read_to_string(dir.join(file)).ok().and_then(|t| {
                        // Drop any XML prolog: inline SVG starts at its root element.
                        t.find("<svg").map(|i| t[i..].to_string())
                    });
                    let body = svg.unwrap_or_else(|| format!("<p>(figure {} is missing)</p>", html_escape(file)));
                    let _ =
                        writeln!(s, "<figure>\n{body}\n<figcaption>{}</figcaption>\n</figure>", html_inline(caption));
                }
            }
        }
        s.push_str(SELF_CHECK);
        s.push_str("</body>\n</html>\n");
        s
    }

    /// Writes `name.md` and `name.html` into `dir`, atomically.
    pub fn write(&self, dir: &Path, name: &str) -> Result<()> {
        let md = dir.join(format!("{name}.md"));
        write_atomic(&md, self.to_markdown().as_bytes()).with_context(|| format!("writing {}", md.display()))?;
        let html = dir.join(format!("{name}.html"));
        write_atomic(&html, self.to_html(dir).as_bytes()).with_context(|| format!("writing {}", html.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc() -> Document {
        let mut d = Document::new("R & D");
        d.push(Block::Heading(2, "Table".into()));
        d.push(Block::Table { header: vec!["a".into(), "b|c".into()], rows: vec![vec!["1".into(), "<2>".into()]] });
        d.push(Block::Para("run `safeswim` **now**".into()));
        d.push(Block::Figure { file: "f.svg".into(), caption: "a figure".into() });
        d
    }

    #[test]
    fn markdown_escapes_table_pipes() {
        let md = doc().to_markdown();
        assert!(md.starts_with("# R & D\n"));
        assert!(md.contains("| a | b\\|c |\n|---|---|\n| 1 | <2> |"));
        assert!(md.contains("![a figure](f.svg)"));
    }

    #[test]
    fn html_escapes_text_inlines_figures_and_keeps_code() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("f.svg"), "<?xml version=\"1.0\"?>\n<svg width=\"1\"></svg>").unwrap();
        let html = doc().to_html(dir.path());
        assert!(html.contains("<title>R &amp; D</title>"));
        assert!(html.contains("<td>&lt;2&gt;</td>"));
        assert!(html.contains("<p>run <code>safeswim</code> <strong>now</strong></p>"));
        assert!(html.contains("<figure>\n<svg width=\"1\"></svg>"));
        assert!(!html.contains("<?xml"));
        let missing = doc().to_html(&dir.path().join("nowhere"));
        assert!(missing.contains("(figure f.svg is missing)"));
    }
}

//! One self-contained HTML page: headings, text, tables and PNG pictures, the pictures embedded
//! as `data:` URIs so that the file needs nothing beside it (no network, no neighbouring files)
//! and prints to PDF from any browser.
//!
//! Everything given as text is escaped; the only markup is the page's own. The style sheet is
//! inline and lays the page out for A4 or Letter paper when printed: pictures scale to the
//! column, figures and tables are not split across pages.

use std::fmt::Write as _;

/// The page's style sheet (inline, so that the file stands alone).
const STYLE: &str = r#"
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; margin: 2em auto; max-width: 60em;
       color: #111; line-height: 1.4; padding: 0 1em; }
h1 { font-size: 1.6em; border-bottom: 2px solid #333; padding-bottom: .2em; }
h2 { font-size: 1.25em; margin-top: 1.6em; border-bottom: 1px solid #aaa; }
h3 { font-size: 1.05em; }
table { border-collapse: collapse; margin: .6em 0; }
th, td { border: 1px solid #bbb; padding: .25em .6em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #eee; }
figure { display: inline-block; margin: .4em .6em .8em 0; vertical-align: top; max-width: 100%; }
figure img { max-width: 100%; height: auto; border: 1px solid #ccc; }
figcaption { font-size: .85em; color: #333; max-width: 40em; }
.note { font-size: .9em; color: #333; }
.key { font-size: 1.3em; font-weight: bold; }
@media print {
  body { margin: 0; max-width: none; }
  h2 { break-after: avoid; page-break-after: avoid; }
  figure, table { break-inside: avoid; page-break-inside: avoid; }
}
"#;

/// The standard base64 alphabet (RFC 4648).
const BASE64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// `bytes` in standard base64 with padding (RFC 4648 section 4).
pub fn base64(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        let sextets = [n >> 18, n >> 12, n >> 6, n];
        for (i, s) in sextets.iter().enumerate() {
            // A chunk of k bytes carries k + 1 sextets; the rest are padding.
            if i <= chunk.len() {
                out.push(BASE64[(s & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// `text` with the five characters HTML gives meaning to replaced by their entities.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// A picture for the page: PNG bytes and the caption under it.
#[derive(Debug, Clone)]
pub struct Picture {
    /// The PNG file's bytes.
    pub png: Vec<u8>,
    /// What the picture shows.
    pub caption: String,
    /// Width to show it at (CSS pixels); `None`: its own width, at most the column's.
    pub width_px: Option<u32>,
}

/// A page under construction.
#[derive(Debug, Clone)]
pub struct Page {
    title: String,
    body: String,
    pictures: usize,
}

impl Page {
    /// An empty page with this title (shown as its first heading too).
    pub fn new(title: &str) -> Page {
        let mut page = Page {
            title: title.to_string(),
            body: String::new(),
            pictures: 0,
        };
        page.heading(1, title);
        page
    }

    /// A heading of `level` 1 to 3 (others are clamped into that range).
    pub fn heading(&mut self, level: u8, text: &str) {
        let l = level.clamp(1, 3);
        let _ = writeln!(self.body, "<h{l}>{}</h{l}>", escape(text));
    }

    /// A paragraph of plain text.
    pub fn paragraph(&mut self, text: &str) {
        let _ = writeln!(self.body, "<p>{}</p>", escape(text));
    }

    /// A paragraph in the smaller type of notes (methods, sources, limits).
    pub fn note(&mut self, text: &str) {
        let _ = writeln!(self.body, "<p class=\"note\">{}</p>", escape(text));
    }

    /// A line in large bold type: the figure the page is read for.
    pub fn key_figure(&mut self, text: &str) {
        let _ = writeln!(self.body, "<p class=\"key\">{}</p>", escape(text));
    }

    /// A table with a header row; each row should have as many cells as the header.
    pub fn table(&mut self, header: &[&str], rows: &[Vec<String>]) {
        self.body.push_str("<table>\n<tr>");
        for h in header {
            let _ = write!(self.body, "<th>{}</th>", escape(h));
        }
        self.body.push_str("</tr>\n");
        for row in rows {
            self.body.push_str("<tr>");
            for cell in row {
                let _ = write!(self.body, "<td>{}</td>", escape(cell));
            }
            self.body.push_str("</tr>\n");
        }
        self.body.push_str("</table>\n");
    }

    /// Pictures side by side (they wrap when the column is too narrow).
    pub fn pictures(&mut self, pictures: &[Picture]) {
        self.body.push_str("<div>\n");
        for p in pictures {
            let width = p
                .width_px
                .map_or(String::new(), |w| format!(" width=\"{w}\""));
            let _ = writeln!(
                self.body,
                "<figure><img alt=\"{alt}\"{width} src=\"data:image/png;base64,{data}\"><figcaption>{alt}</figcaption></figure>",
                alt = escape(&p.caption),
                data = base64(&p.png),
            );
            self.pictures += 1;
        }
        self.body.push_str("</div>\n");
    }

    /// How many pictures the page holds.
    pub fn picture_count(&self) -> usize {
        self.pictures
    }

    /// The whole page as one HTML document.
    pub fn render(&self) -> String {
        format!(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{}</body>\n</html>\n",
            escape(&self.title),
            self.body
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_test_vectors() {
        // RFC 4648 section 10.
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (plain, coded) in cases {
            assert_eq!(base64(plain.as_bytes()), coded, "{plain:?}");
        }
        assert_eq!(base64(&[0xff, 0xfe, 0xfd]), "//79");
    }

    #[test]
    fn text_is_escaped_everywhere() {
        let mut page = Page::new("a <b> & \"c\"");
        page.paragraph("<script>alert(1)</script>");
        page.table(&["<x>"], &[vec!["1 < 2".into()]]);
        let html = page.render();
        assert!(!html.contains("<script>"));
        assert!(!html.contains("<b>"));
        assert!(html.contains("&lt;script&gt;"));
        assert!(html.contains("1 &lt; 2"));
    }

    #[test]
    fn pictures_are_embedded_and_counted() {
        let mut page = Page::new("t");
        page.pictures(&[
            Picture {
                png: vec![1, 2, 3],
                caption: "one".into(),
                width_px: Some(200),
            },
            Picture {
                png: vec![4],
                caption: "two".into(),
                width_px: None,
            },
        ]);
        assert_eq!(page.picture_count(), 2);
        let html = page.render();
        assert_eq!(html.matches("data:image/png;base64,").count(), 2);
        assert!(html.contains("AQID"));
        assert!(!html.contains("http"));
    }
}

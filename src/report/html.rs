//! The HTML building blocks of the report: escaping, base64 data URIs, tables.
//!
//! Every string that comes from a file or a file name passes through [`escape`] before it is
//! put into the page (text and attribute values alike), so a sample named
//! `<script>alert(1)</script>` is shown as text and never runs.

use std::fmt::Write;

/// Escapes `s` for HTML text and for quoted attribute values: `& < > " '`.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Standard base64 (RFC 4648 §4, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A `data:` URI of an image (`mime` e.g. `image/png`).
pub fn data_uri(mime: &str, bytes: &[u8]) -> String {
    format!("data:{mime};base64,{}", base64(bytes))
}

/// A table: `head` cells and `rows` of cells, all escaped here. A row's first cell is a header
/// cell when `row_heads` is true.
pub fn table(head: &[&str], rows: &[Vec<String>], class: &str) -> String {
    let mut s = format!("<table class=\"{}\"><thead><tr>", escape(class));
    for h in head {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr></thead><tbody>");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let _ = write!(s, "<td>{}</td>", escape(c));
        }
        s.push_str("</tr>");
    }
    s.push_str("</tbody></table>\n");
    s
}

/// A number for a person: 4 significant digits, `—` when missing or not finite.
pub fn num(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => {
            if v == 0.0 {
                "0".into()
            } else if v.abs() >= 1e5 || v.abs() < 1e-3 {
                format!("{v:.3e}")
            } else {
                let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
                format!("{v:.digits$}")
            }
        }
        _ => "—".into(),
    }
}

/// A p-value for a person: `<0.0001` below that, 3 significant digits above.
pub fn pval(p: Option<f64>) -> String {
    match p {
        Some(p) if p.is_finite() && p < 1e-4 => "<0.0001".into(),
        Some(p) if p.is_finite() => format!("{p:.4}"),
        _ => "—".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_makes_a_script_file_name_text() {
        let name = "<script>alert(1)</script>.png";
        let e = escape(name);
        assert_eq!(e, "&lt;script&gt;alert(1)&lt;/script&gt;.png");
        assert!(!e.contains('<') && !e.contains('>'));
        // Attribute breakout: quotes become entities.
        assert_eq!(
            escape("x\" onerror=\"alert(1)' &"),
            "x&quot; onerror=&quot;alert(1)&#39; &amp;"
        );
        // Cells of a table are escaped too.
        let t = table(&["<b>"], &[vec![name.to_string()]], "c");
        assert!(!t.contains("<script>") && t.contains("&lt;b&gt;"));
    }

    #[test]
    fn base64_matches_rfc4648_test_vectors() {
        // RFC 4648 §10.
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o, "{i}");
        }
    }

    #[test]
    fn numbers_for_people() {
        assert_eq!(num(Some(46.272611)), "46.27");
        assert_eq!(num(Some(0.5)), "0.5000");
        assert_eq!(num(Some(6598370.7)), "6.598e6");
        assert_eq!(num(None), "—");
        assert_eq!(pval(Some(5.5e-7)), "<0.0001");
        assert_eq!(pval(Some(0.0180349)), "0.0180");
    }
}

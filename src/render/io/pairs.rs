//! Plain bond tables: one intact bond per line as two whitespace-separated particle ids
//! (`id1 id2`, further columns ignored), as a Yade script writes its intact interactions
//! (`for i in O.interactions: print(i.id1, i.id2)`). Blank lines and `#` comments are skipped;
//! a first line whose first two fields are not both integers is a header (`id1 id2`).

use super::{Bond, FileId};
use crate::error::{Error, Result};
use std::path::Path;

fn two_ids(line: &str) -> Option<(u64, u64)> {
    let mut t = line.split_whitespace();
    let a = t.next()?.parse().ok()?;
    let b = t.next()?.parse().ok()?;
    Some((a, b))
}

/// Whether `text` reads as a plain id-pair table: its first data line (after comments and an
/// optional header) has two integer ids, separated by whitespace.
pub fn looks_like_pairs(text: &str) -> bool {
    let mut data = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    match data.next() {
        Some(first) if two_ids(first).is_some() => true,
        Some(first) if !first.contains(',') => data.next().and_then(two_ids).is_some(),
        _ => false,
    }
}

/// Parses a plain id-pair table (every bond intact). Errors name the line.
pub fn parse(path: &Path, text: &str) -> Result<Vec<Bond>> {
    let mut out = Vec::new();
    let mut seen_data = false;
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        match two_ids(l) {
            Some((a, b)) => {
                seen_data = true;
                out.push(Bond {
                    a: FileId(a),
                    b: FileId(b),
                    intact: true,
                });
            }
            None if !seen_data => {} // the header
            None => {
                return Err(Error::parse(
                    path,
                    Some(i + 1),
                    format!(
                        "`{l}` is not two particle ids (a plain bond table has `id1 id2` per line)"
                    ),
                ))
            }
        }
    }
    if out.is_empty() {
        return Err(Error::parse(path, None, "the bond table has no bonds"));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_and_without_a_header() {
        let p = Path::new("b.txt");
        let a = parse(p, "0 1\n1 2\n").unwrap();
        let b = parse(p, "# intact bonds\nid1 id2\n0 1\n\n1 2 0.5\n").unwrap();
        assert_eq!(a, b);
        assert_eq!(a[1].b, FileId(2));
        assert!(looks_like_pairs("id1 id2\n0 1\n"));
        assert!(looks_like_pairs("0\t1\n"));
        assert!(!looks_like_pairs("ID,X,Y\n1,2,3\n"));
        let e = parse(p, "0 1\n1 x\n").unwrap_err().to_string();
        assert!(
            e.contains("b.txt:2") && e.contains("not two particle ids"),
            "{e}"
        );
    }
}

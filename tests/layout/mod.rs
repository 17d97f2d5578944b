//! The crate's layout as a checked fact: the DEM engine (`src/sim/`) is a leaf that imports
//! nothing of the crate but `error` and `table`; the modules' import graph has no circle; the
//! experiments sit above the renderer and the scorer. (`same_outputs.sh` beside this file shows
//! a refactor leaves the shipped scenarios' outputs byte-identical.)

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// `crate::NAME` paths used in `text` (top-level module names), including those in `use` lists.
fn crate_refs(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (i, _) in text.match_indices("crate::") {
        let rest = &text[i + 7..];
        if rest.starts_with('{') {
            // `use crate::{a, b::c}`: every top-level name in the list.
            let end = rest.find('}').unwrap_or(rest.len());
            for item in rest[1..end].split(',') {
                let name: String = item
                    .trim()
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() {
                    out.insert(name);
                }
            }
        } else {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                out.insert(name);
            }
        }
    }
    out
}

/// Code only: comments and doc comments dropped (a doc may mention a module it does not use).
fn code_of(text: &str) -> String {
    text.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Top-level module → the top-level modules it imports, from the sources under `src/`.
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut stack = vec![src.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let rel = p.strip_prefix(&src).unwrap();
                let top = rel
                    .components()
                    .next()
                    .unwrap()
                    .as_os_str()
                    .to_string_lossy()
                    .trim_end_matches(".rs")
                    .to_string();
                if ["lib", "main", "cli", "doc_defaults"].contains(&top.as_str()) {
                    continue;
                }
                let text = std::fs::read_to_string(&p).unwrap();
                // Unit tests may reach anywhere; the layout is about the library's code.
                let code = code_of(text.split("#[cfg(test)]").next().unwrap());
                let refs = crate_refs(&code);
                let entry = g.entry(top.clone()).or_default();
                entry.extend(refs.into_iter().filter(|r| *r != top));
            }
        }
    }
    g
}

#[test]
fn the_engine_is_a_leaf() {
    let g = graph();
    let sim = &g["sim"];
    let allowed: BTreeSet<String> = ["error", "table"].map(String::from).into();
    assert!(
        sim.is_subset(&allowed),
        "src/sim imports {:?}",
        sim.difference(&allowed).collect::<Vec<_>>()
    );
    // And the experiments are above the renderer and the scorer, not the other way round.
    for m in ["render", "section", "scores", "stats", "model", "validate"] {
        assert!(
            !g.get(m).is_some_and(|s| s.contains("experiment")),
            "{m} imports experiment"
        );
    }
    assert!(g["experiment"].contains("sim") && g["experiment"].contains("render"));
}

#[test]
fn no_import_circles_between_modules() {
    let g = graph();
    // Depth-first search for a back edge; report the circle.
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        path.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let k = path.iter().position(|x| x == m).unwrap();
                    let mut c = path[k..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(m, g, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, &g, &mut state, &mut Vec::new()) {
                panic!("import circle: {}", c.join(" → "));
            }
        }
    }
}

//! The tracker's modules form layers: no module uses one that (directly or through others)
//! uses it back, and the storage floor uses no stage.
//!
//! Read from the sources: a module `a` uses `b` when its code outside `#[cfg(test)]` names
//! `crate::b` (in a path or a `use crate::{b, ...}` group).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Each module of `src/` (file name without `.rs`, `lib` left out) and the modules it uses.
fn module_graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = BTreeMap::new();
    for entry in std::fs::read_dir(&src).expect("src directory") {
        let path = entry.expect("entry").path();
        let Some(name) = path.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        if path.extension().is_some_and(|e| e == "rs") && name != "lib" {
            let text = std::fs::read_to_string(&path).expect("source file");
            files.insert(name.to_string(), text);
        }
    }
    let names: BTreeSet<String> = files.keys().cloned().collect();
    files
        .iter()
        .map(|(name, text)| {
            let code = text.split("#[cfg(test)]\nmod tests").next().unwrap_or(text);
            let code: String = code
                .lines()
                .map(|l| l.split("//").next().unwrap_or(""))
                .collect::<Vec<_>>()
                .join("\n");
            let mut uses = BTreeSet::new();
            for (i, _) in code.match_indices("crate::") {
                let rest = &code[i + "crate::".len()..];
                if let Some(group) = rest.strip_prefix('{') {
                    let group = &group[..group.find('}').unwrap_or(group.len())];
                    for item in group.split(',') {
                        let m = item.trim().split("::").next().unwrap_or("").trim();
                        uses.insert(m.to_string());
                    }
                } else {
                    let m: String = rest
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    uses.insert(m);
                }
            }
            uses.retain(|m| names.contains(m) && m != name);
            (name.clone(), uses)
        })
        .collect()
}

/// A cycle through `start`, if there is one: the modules along it.
fn cycle_from(graph: &BTreeMap<String, BTreeSet<String>>, start: &str) -> Option<Vec<String>> {
    fn walk(
        graph: &BTreeMap<String, BTreeSet<String>>,
        at: &str,
        start: &str,
        path: &mut Vec<String>,
        seen: &mut BTreeSet<String>,
    ) -> bool {
        for next in &graph[at] {
            if next == start {
                return true;
            }
            if seen.insert(next.clone()) {
                path.push(next.clone());
                if walk(graph, next, start, path, seen) {
                    return true;
                }
                path.pop();
            }
        }
        false
    }
    let mut path = vec![start.to_string()];
    let mut seen = BTreeSet::new();
    walk(graph, start, start, &mut path, &mut seen).then_some(path)
}

#[test]
fn no_module_uses_one_that_uses_it_back() {
    let graph = module_graph();
    assert!(graph.len() >= 15, "only {} modules read", graph.len());
    // The reader sees real edges (a control: the detector runs the stages).
    assert!(graph["detector"].contains("threshold") && graph["detector"].contains("decode"));
    for name in graph.keys() {
        if let Some(cycle) = cycle_from(&graph, name) {
            panic!("import cycle: {} -> {name}", cycle.join(" -> "));
        }
    }
}

#[test]
fn the_storage_floor_uses_no_stage() {
    let graph = module_graph();
    let floor: Vec<_> = graph["storage"].iter().filter(|m| *m != "params").collect();
    assert!(floor.is_empty(), "storage uses {floor:?}");
    // The sizes roof composes every stage that owns buffers.
    for stage in [
        "threshold",
        "contour",
        "quad",
        "detector",
        "track",
        "pipeline",
    ] {
        assert!(graph["sizes"].contains(stage), "sizes does not use {stage}");
    }
}

//! Tables of runs, one row per run: metrics flattened to dotted columns,
//! written as CSV.

use serde_json::{Map, Value as Json};

/// `{"a": {"b": 1}}` → column `a.b` = 1.
pub(crate) fn flatten(prefix: &str, value: &Json, row: &mut Map<String, Json>) {
    match value {
        Json::Object(map) => {
            for (k, v) in map {
                flatten(&if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") }, v, row);
            }
        }
        v => {
            row.insert(prefix.to_string(), v.clone());
        }
    }
}

/// A CSV cell: strings bare, lists and tables as compact JSON, quoted when
/// they hold a comma, a quote or a line break.
fn cell(v: &Json) -> String {
    let text = match v {
        Json::String(s) => s.clone(),
        Json::Null => String::new(),
        v => v.to_string(),
    };
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text
    }
}

/// CSV of `rows`: the columns in order of first appearance, an empty cell
/// where a row lacks one.
pub(crate) fn csv(rows: &[Map<String, Json>]) -> String {
    let mut columns: Vec<&String> = Vec::new();
    for row in rows {
        for key in row.keys() {
            if !columns.contains(&key) {
                columns.push(key);
            }
        }
    }
    let mut out = columns.iter().map(|c| cell(&Json::String(c.to_string()))).collect::<Vec<_>>().join(",");
    out.push('\n');
    for row in rows {
        let cells: Vec<String> = columns.iter().map(|c| row.get(*c).map_or(String::new(), cell)).collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

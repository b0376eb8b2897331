//! Writes the error tables of `docs/integration.md` (between its
//! `integration-candidates` and `integration-table` markers) from
//! [`velogym_core::integration_error`]; `tests/integration_accuracy.rs`
//! checks that the file holds what this writes.
//!
//! Run: `cargo run --release -p velogym-core --example integration_table`

use velogym_core::integration_error::{candidates, candidates_markdown, fitted_sim, groups, markdown, rows};

/// `doc` with the text between the `name` markers replaced by `table`.
fn replaced(doc: &str, name: &str, table: &str) -> String {
    let (begin, end) = (format!("<!-- {name} begin -->\n"), format!("<!-- {name} end -->"));
    let start = doc.find(&begin).expect("begin marker") + begin.len();
    let stop = doc.find(&end).expect("end marker");
    format!("{}{}{}", &doc[..start], table, &doc[stop..])
}

fn main() {
    let groups = groups();
    let summary = candidates_markdown(&groups, &candidates());
    let all: Vec<_> = groups.into_iter().flat_map(|(_, cases)| cases).collect();
    let table = markdown(&rows(&all, fitted_sim()));
    print!("{summary}\n{table}");
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/integration.md");
    let doc = std::fs::read_to_string(path).expect("docs/integration.md");
    let doc = replaced(&doc, "integration-candidates", &summary);
    std::fs::write(path, replaced(&doc, "integration-table", &table)).expect("writes docs/integration.md");
}

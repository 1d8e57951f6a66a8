//! The host API is documented in one place, the doc comments of the SDK's
//! `Host` (plugin-api/src/sdk.rs); the README's table of host calls is
//! derived from them. This test rebuilds the table and fails when the
//! README's copy differs; `GANTRY_BLESS=1 cargo test --test host_api_docs`
//! rewrites it.

use gantry_tests::repo_root;

const BEGIN: &str =
    "<!-- host-api-table: generated from plugin-api/src/sdk.rs by tests/tests/host_api_docs.rs -->";
const END: &str = "<!-- host-api-table end -->";

/// One public method of `Host`: its name, its arguments and its doc.
struct Call {
    name: String,
    arguments: Vec<String>,
    doc: String,
}

/// The public methods of `impl Host` in the SDK's source, in file order.
fn host_calls(sdk: &str) -> Vec<Call> {
    let start = sdk.find("impl<'a, 'h> Host<'a, 'h> {").expect("impl Host");
    let body = &sdk[start..];
    let end = body.find("\n}\n").expect("the end of impl Host");
    let mut calls = Vec::new();
    let mut doc: Vec<String> = Vec::new();
    let mut lines = body[..end].lines();
    while let Some(line) = lines.next() {
        let line = line.trim();
        if let Some(text) = line.strip_prefix("///") {
            doc.push(text.trim().to_owned());
            continue;
        }
        if let Some(rest) = line.strip_prefix("pub fn ") {
            // The signature up to the body's brace, on one line.
            let mut signature = rest.to_owned();
            while !signature.contains('{') {
                signature.push(' ');
                signature.push_str(lines.next().expect("a signature").trim());
            }
            let name: String = signature
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            let open = signature.find('(').expect("arguments");
            let mut depth = 0;
            let mut close = open;
            for (i, c) in signature[open..].char_indices() {
                match c {
                    '(' | '<' | '[' => depth += 1,
                    ')' | '>' | ']' => depth -= 1,
                    _ => {}
                }
                if depth == 0 {
                    close = open + i;
                    break;
                }
            }
            let arguments = split_top_level(&signature[open + 1..close])
                .into_iter()
                .filter(|a| !a.contains("self"))
                .map(|a| a.split(':').next().unwrap_or("").trim().to_owned())
                .filter(|a| !a.is_empty())
                .collect();
            calls.push(Call {
                name,
                arguments,
                doc: unlink(&doc.join(" ")),
            });
        }
        doc.clear();
    }
    calls
}

/// Splits at commas outside brackets.
fn split_top_level(text: &str) -> Vec<String> {
    let (mut parts, mut current, mut depth) = (Vec::new(), String::new(), 0);
    for c in text.chars() {
        match c {
            '(' | '<' | '[' => depth += 1,
            ')' | '>' | ']' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(std::mem::take(&mut current));
                continue;
            }
            _ => {}
        }
        current.push(c);
    }
    parts.push(current);
    parts
}

/// Rustdoc links as plain code: "[`x`](path)" and "[`x`]" become "`x`".
fn unlink(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(at) = rest.find("[`") {
        out.push_str(&rest[..at]);
        let after = &rest[at + 1..];
        let Some(close) = after.find("`]") else {
            out.push_str(&rest[at..]);
            return out;
        };
        out.push_str(&after[..close + 1]);
        rest = &after[close + 2..];
        if rest.starts_with('(') {
            rest = rest.find(')').map_or("", |end| &rest[end + 1..]);
        }
    }
    out.push_str(rest);
    out.replace('|', "\\|")
}

fn table(calls: &[Call]) -> String {
    let mut out = format!("{BEGIN}\n\n| call | what it does |\n|---|---|\n");
    for call in calls {
        out.push_str(&format!(
            "| `{}({})` | {} |\n",
            call.name,
            call.arguments.join(", "),
            call.doc
        ));
    }
    out.push('\n');
    out.push_str(END);
    out
}

#[test]
fn the_readme_table_of_host_calls_is_the_sdk_docs() {
    let root = repo_root();
    let sdk = std::fs::read_to_string(root.join("plugin-api/src/sdk.rs")).unwrap();
    let calls = host_calls(&sdk);
    assert!(calls.len() > 30, "only {} host calls found", calls.len());
    for call in &calls {
        assert!(
            !call.doc.is_empty(),
            "Host::{} has no doc comment in sdk.rs",
            call.name
        );
    }
    let expected = table(&calls);
    let readme_file = root.join("README.md");
    let readme = std::fs::read_to_string(&readme_file).unwrap();
    let (Some(begin), Some(end)) = (readme.find(BEGIN), readme.find(END)) else {
        panic!("README.md has no generated host-API table (markers {BEGIN} … {END})");
    };
    let current = &readme[begin..end + END.len()];
    if current != expected {
        if std::env::var_os("GANTRY_BLESS").is_some() {
            let updated = format!(
                "{}{expected}{}",
                &readme[..begin],
                &readme[end + END.len()..]
            );
            std::fs::write(&readme_file, updated).unwrap();
        } else {
            panic!(
                "README.md's host-API table differs from the SDK's doc comments; \
                 run `GANTRY_BLESS=1 cargo test --test host_api_docs` to regenerate it"
            );
        }
    }
}

#[test]
fn links_in_doc_comments_become_plain_code() {
    assert_eq!(
        unlink("see [`Host::plan_motion`] or [`Stop`](crate::abi::Stop) | x"),
        "see `Host::plan_motion` or `Stop` \\| x"
    );
}

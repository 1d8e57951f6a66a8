//! `gantry plugins`: every library found in the plugin directories.

use gantry_plugin_api::abi::{ParamSpec, ParamValue};
use serde::Serialize;
use serde_json::json;

use super::PluginDirs;
use crate::plugins::{PluginRegistry, plugin_dirs};

/// One library, as `gantry plugins --json` prints it.
#[derive(Debug, Serialize)]
struct Entry {
    /// The plugin's name, or the file's path when it declared none.
    name: String,
    version: Option<String>,
    api_version: Option<String>,
    path: String,
    status: &'static str,
    error: Option<String>,
    description: Option<String>,
    parameters: Vec<serde_json::Value>,
}

/// A declared parameter as JSON: name, doc, type, default, and the bounds
/// that are finite.
fn parameter_json(spec: &ParamSpec) -> serde_json::Value {
    let (kind, default) = match &spec.default {
        ParamValue::Number(x) => ("number", json!(x)),
        ParamValue::Integer(i) => ("integer", json!(i)),
        ParamValue::Bool(b) => ("bool", json!(b)),
        ParamValue::Text(t) => ("text", json!(t.as_str())),
        ParamValue::Numbers(v) => ("numbers", json!(v.as_slice())),
    };
    let mut entry = json!({
        "name": spec.name.as_str(),
        "doc": spec.doc.as_str(),
        "type": kind,
        "default": default,
    });
    for (key, bound) in [("min", spec.min), ("max", spec.max)] {
        if bound.is_finite() {
            entry[key] = if kind == "integer" {
                json!(bound as i64)
            } else {
                json!(bound)
            };
        }
    }
    entry
}

fn entries(registry: &PluginRegistry) -> Vec<Entry> {
    let mut entries: Vec<(usize, Entry)> = Vec::new();
    for plugin in &registry.loaded {
        let parameters = plugin.parameters().iter().map(parameter_json).collect();
        entries.push((
            0,
            Entry {
                name: plugin.name().to_owned(),
                version: Some(plugin.info.version.to_string()),
                api_version: Some(plugin.info.api_version.to_string()),
                path: plugin.path.display().to_string(),
                status: "loaded",
                error: None,
                description: Some(plugin.info.description.to_string()),
                parameters,
            },
        ));
    }
    for failure in &registry.failures {
        entries.push((
            1,
            Entry {
                name: failure
                    .name
                    .clone()
                    .unwrap_or_else(|| failure.path.display().to_string()),
                version: None,
                api_version: failure.api_version.clone(),
                path: failure.path.display().to_string(),
                status: "error",
                error: Some(failure.reason.clone()),
                description: None,
                parameters: Vec::new(),
            },
        ));
    }
    entries.sort_by(|a, b| (a.0, &a.1.path).cmp(&(b.0, &b.1.path)));
    entries.into_iter().map(|(_, e)| e).collect()
}

/// Lists the plugins; exit code 0 even when some failed to load (the list
/// says which), 2 when the JSON cannot be written.
pub fn list(dirs: &PluginDirs, json: bool) -> anyhow::Result<i32> {
    let registry = PluginRegistry::scan(&plugin_dirs(&dirs.dirs));
    let entries = entries(&registry);
    if json {
        println!("{}", serde_json::to_string_pretty(&entries)?);
        return Ok(0);
    }
    println!("plugin directories: {}", registry.dirs_text());
    for e in &entries {
        match &e.error {
            None => {
                println!(
                    "  {} {} (api {}) — {}\n    {}",
                    e.name,
                    e.version.as_deref().unwrap_or(""),
                    e.api_version.as_deref().unwrap_or(""),
                    e.path,
                    e.description.as_deref().unwrap_or("")
                );
                for p in &e.parameters {
                    let range = match (p.get("min"), p.get("max")) {
                        (Some(lo), Some(hi)) => format!(", in [{lo}, {hi}]"),
                        _ => String::new(),
                    };
                    println!(
                        "      {} ({}, default {}{range}): {}",
                        p["name"].as_str().unwrap_or(""),
                        p["type"].as_str().unwrap_or(""),
                        p["default"],
                        p["doc"].as_str().unwrap_or("")
                    );
                }
            }
            Some(reason) => println!("  ERROR {}\n    {reason}", e.path),
        }
    }
    if entries.is_empty() {
        println!("  no plugin libraries found");
    }
    Ok(0)
}

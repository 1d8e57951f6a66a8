//! Checking a controller's scene parameters against what its plugin declares.

use abi_stable::std_types::RVec;
use gantry_plugin_api::abi::{Param, ParamSpec, ParamValue};

/// Builds the full parameter list for an instance: every declared parameter,
/// with the scene's value (type- and range-checked) or the default.
/// Errors name the parameter and say what was expected.
pub fn resolve_parameters(specs: &[ParamSpec], given: &toml::Table) -> Result<RVec<Param>, String> {
    if let Some(unknown) = given
        .keys()
        .find(|k| !specs.iter().any(|s| s.name.as_str() == k.as_str()))
    {
        let known: Vec<&str> = specs.iter().map(|s| s.name.as_str()).collect();
        return Err(if known.is_empty() {
            format!("unknown parameter `{unknown}`: this plugin takes no parameters")
        } else {
            format!(
                "unknown parameter `{unknown}`; the plugin declares: {}",
                known.join(", ")
            )
        });
    }
    specs
        .iter()
        .map(|spec| {
            let value = match given.get(spec.name.as_str()) {
                Some(value) => convert(spec, value)?,
                None => spec.default.clone(),
            };
            Ok(Param {
                name: spec.name.clone(),
                value,
            })
        })
        .collect()
}

/// Converts one TOML value to the declared type, checking the range.
fn convert(spec: &ParamSpec, value: &toml::Value) -> Result<ParamValue, String> {
    let name = spec.name.as_str();
    let in_range = |x: f64| -> Result<f64, String> {
        if x.is_finite() && spec.min <= x && x <= spec.max {
            Ok(x)
        } else {
            Err(format!(
                "parameter `{name}` = {x} is outside its range [{}, {}]",
                spec.min, spec.max
            ))
        }
    };
    let as_number = |v: &toml::Value| match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let wrong = |wanted: &str| {
        format!(
            "parameter `{name}` must be {wanted}, not `{value}` ({})",
            value.type_str()
        )
    };
    match (&spec.default, value) {
        (ParamValue::Number(_), v) => as_number(v)
            .ok_or_else(|| wrong("a number"))
            .and_then(in_range)
            .map(ParamValue::Number),
        (ParamValue::Integer(_), toml::Value::Integer(i)) => {
            in_range(*i as f64).map(|_| ParamValue::Integer(*i))
        }
        (ParamValue::Integer(_), _) => Err(wrong("an integer")),
        (ParamValue::Bool(_), toml::Value::Boolean(b)) => Ok(ParamValue::Bool(*b)),
        (ParamValue::Bool(_), _) => Err(wrong("true or false")),
        (ParamValue::Text(_), toml::Value::String(s)) => Ok(ParamValue::Text(s.as_str().into())),
        (ParamValue::Text(_), _) => Err(wrong("a string")),
        (ParamValue::Numbers(_), toml::Value::Array(items)) => items
            .iter()
            .map(|v| {
                as_number(v)
                    .ok_or_else(|| wrong("a list of numbers"))
                    .and_then(in_range)
            })
            .collect::<Result<Vec<f64>, String>>()
            .map(|v| ParamValue::Numbers(v.into())),
        (ParamValue::Numbers(_), _) => Err(wrong("a list of numbers")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn specs() -> Vec<ParamSpec> {
        vec![
            ParamSpec {
                name: "gain".into(),
                doc: "".into(),
                default: ParamValue::Number(1.0),
                min: 0.0,
                max: 10.0,
            },
            ParamSpec {
                name: "samples".into(),
                doc: "".into(),
                default: ParamValue::Integer(5),
                min: 1.0,
                max: 100.0,
            },
        ]
    }

    fn table(text: &str) -> toml::Table {
        text.parse().unwrap()
    }

    #[test]
    fn defaults_fill_missing_values_and_integers_widen_to_numbers() {
        let params = resolve_parameters(&specs(), &table("gain = 2")).unwrap();
        assert_eq!(params[0].value, ParamValue::Number(2.0));
        assert_eq!(params[1].value, ParamValue::Integer(5));
    }

    #[test]
    fn unknown_names_wrong_types_and_out_of_range_values_are_refused() {
        let e = resolve_parameters(&specs(), &table("gian = 2")).unwrap_err();
        assert!(
            e.contains("unknown parameter `gian`") && e.contains("gain, samples"),
            "{e}"
        );
        let e = resolve_parameters(&specs(), &table("samples = 2.5")).unwrap_err();
        assert!(e.contains("must be an integer"), "{e}");
        let e = resolve_parameters(&specs(), &table("gain = 11.0")).unwrap_err();
        assert!(e.contains("outside its range [0, 10]"), "{e}");
    }
}

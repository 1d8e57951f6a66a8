//! `gantry query`: JSON Lines in, one answer per line out, bad requests
//! answered with an error while the loop goes on. Values checked against
//! closed forms of the planar3 arm (joints about z; links 0.4, 0.3 and
//! 0.2 m; the base joint 0.1 m up).

use std::io::Write;
use std::process::{Command, Stdio};

use gantry_tests::{gantry_exe, repo_root};

fn ask(args: &[&str], requests: &[&str]) -> Vec<serde_json::Value> {
    let mut child = Command::new(gantry_exe())
        .arg("query")
        .args(args)
        .current_dir(repo_root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    for r in requests {
        writeln!(stdin, "{r}").unwrap();
    }
    drop(stdin);
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success());
    let text = String::from_utf8(output.stdout).unwrap();
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn fk_and_jacobian_of_a_planar_arm_match_the_closed_form() {
    let (q1, q2, q3) = (0.4_f64, -1.1_f64, 0.7_f64);
    let request = format!(
        r#"{{"op":"fk","frame":"tool_tip","q":{{"shoulder":{q1},"elbow":{q2},"wrist":{q3}}}}}"#
    );
    let answers = ask(&["--urdf", "scenes/robots/planar3.urdf"], &[&request]);
    let a = &answers[0];
    let (s1, s12, s123) = (q1.sin(), (q1 + q2).sin(), (q1 + q2 + q3).sin());
    let (c1, c12, c123) = (q1.cos(), (q1 + q2).cos(), (q1 + q2 + q3).cos());
    let p: Vec<f64> = serde_json::from_value(a["position"].clone()).unwrap();
    let expected = [
        0.4 * c1 + 0.3 * c12 + 0.2 * c123,
        0.4 * s1 + 0.3 * s12 + 0.2 * s123,
        0.1,
    ];
    for (got, want) in p.iter().zip(expected) {
        assert!((got - want).abs() < 1e-12, "{p:?} vs {expected:?}");
    }
    assert_eq!(
        a["joints"],
        serde_json::json!(["shoulder", "elbow", "wrist"])
    );
    let j: Vec<Vec<f64>> = serde_json::from_value(a["jacobian"].clone()).unwrap();
    let dx = [
        -(0.4 * s1 + 0.3 * s12 + 0.2 * s123),
        -(0.3 * s12 + 0.2 * s123),
        -0.2 * s123,
    ];
    let dy = [
        0.4 * c1 + 0.3 * c12 + 0.2 * c123,
        0.3 * c12 + 0.2 * c123,
        0.2 * c123,
    ];
    for k in 0..3 {
        assert!(
            (j[0][k] - dx[k]).abs() < 1e-12 && (j[1][k] - dy[k]).abs() < 1e-12,
            "{j:?}"
        );
        assert!((j[5][k] - 1.0).abs() < 1e-15, "rotation about z");
    }
    let r: Vec<Vec<f64>> = serde_json::from_value(a["rotation"].clone()).unwrap();
    let t = q1 + q2 + q3;
    assert!(
        (r[0][0] - t.cos()).abs() < 1e-12
            && (r[0][1] + t.sin()).abs() < 1e-12
            && (r[1][0] - t.sin()).abs() < 1e-12
    );
}

#[test]
fn bad_requests_get_an_error_and_the_loop_goes_on() {
    let answers = ask(
        &["scenes/demo.toml"],
        &[
            "not json",
            r#"{"op":"fk","frame":"hand"}"#,
            r#"{"op":"fk","robot":"arm_west","frame":"hand","q":{"elbo":1}}"#,
            r#"{"op":"warp","robot":"arm_west"}"#,
            r#"{"op":"rnea","robot":"arm_west","q":{"elbow":0.5}}"#,
            r#"{"op":"mass_matrix","robot":"arm_east"}"#,
        ],
    );
    assert_eq!(answers.len(), 6);
    assert!(answers[0]["error"].as_str().unwrap().contains("not JSON"));
    assert!(
        answers[1]["error"]
            .as_str()
            .unwrap()
            .contains("the scene has 4 robots")
    );
    assert!(
        answers[2]["error"]
            .as_str()
            .unwrap()
            .contains("no actuated joint `elbo`")
    );
    assert!(
        answers[3]["error"]
            .as_str()
            .unwrap()
            .contains("unknown op `warp`")
    );
    // planar3 moves in a horizontal plane: gravity loads no joint at rest.
    for (_, tau) in answers[4]["tau"].as_object().unwrap() {
        assert!(tau.as_f64().unwrap().abs() < 1e-12, "{}", answers[4]);
    }
    let b: Vec<Vec<f64>> = serde_json::from_value(answers[5]["B"].clone()).unwrap();
    assert_eq!(b.len(), 3);
    assert!((b[0][1] - b[1][0]).abs() < 1e-15 && b[0][0] > b[1][1] && b[1][1] > b[2][2]);
}

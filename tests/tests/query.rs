//! `gantry query`: JSON Lines in, one answer per line out, bad requests
//! answered with an error while the loop goes on. Values checked against
//! closed forms of the planar3 arm (joints about z; links 0.4, 0.3 and
//! 0.2 m; the base joint 0.1 m up).

fn ask(args: &[&str], requests: &[&str]) -> Vec<serde_json::Value> {
    let requests: Vec<String> = requests.iter().map(|r| (*r).to_owned()).collect();
    gantry_tests::query(args, &requests)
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

/// The kinematics host calls carry the host's answers across the plugin ABI
/// intact: the probe plugin's report equals `gantry query` on the same scene.
#[test]
fn plugins_get_the_same_kinematics_through_the_host_api() {
    let dir = gantry_tests::scratch_dir("query-host-api");
    let scene = gantry_tests::write_scene(
        &dir,
        "arm.toml",
        "[simulation]\nduration = 0.02\ngravity = [0.0, 0.0, -9.81]\n\n[[robot]]\nname = \"arm\"\n\
         urdf = \"@ROBOTS@/lwr4.urdf\"\nposition = [0.2, -0.1, 0.3]\nrpy = [0.1, 0.2, 0.3]\n\
         initial = { a1 = 0.3, a2 = -0.5, e1 = 0.7, a3 = 1.1, a4 = -0.2, a5 = 0.4, a6 = 0.9 }\n\n\
         [[controller]]\nname = \"probe\"\nplugin = \"probe\"\nrobots = [\"arm\"]\n\
         [controller.parameters]\nkinematics_frame = \"tool\"\n",
    );
    let (run, report) = gantry_tests::run_scene(&scene, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let k = &gantry_tests::controller(&report, "probe")["report"]["kinematics"];
    assert!(
        k["unknown_link"]
            .as_str()
            .unwrap()
            .contains("robot `arm` has no link `no such link`")
    );
    let q = r#"{"a1":0.3,"a2":-0.5,"e1":0.7,"a3":1.1,"a4":-0.2,"a5":0.4,"a6":0.9}"#;
    let v = r#"{"a1":0.1,"a2":0.1,"e1":0.1,"a3":0.1,"a4":0.1,"a5":0.1,"a6":0.1}"#;
    let a = v.replace("0.1", "0.2");
    let answers = ask(
        &[scene.to_str().unwrap()],
        &[
            &format!(r#"{{"op":"fk","frame":"tool","q":{q}}}"#),
            &format!(r#"{{"op":"com","q":{q}}}"#),
            &format!(r#"{{"op":"rnea","q":{q},"v":{v},"a":{a}}}"#),
            &format!(r#"{{"op":"mass_matrix","q":{q}}}"#),
        ],
    );
    assert_eq!(k["position"], answers[0]["position"]);
    assert_eq!(k["jacobian"], answers[0]["jacobian"]);
    assert_eq!(k["com"], answers[1]["com"]);
    assert_eq!(k["com_jacobian"], answers[1]["jacobian"]);
    assert_eq!(k["mass"], answers[1]["mass"]);
    assert_eq!(k["B"], answers[3]["B"]);
    let names = ["a1", "a2", "e1", "a3", "a4", "a5", "a6"];
    for (i, name) in names.iter().enumerate() {
        assert_eq!(k["tau"][i], answers[2]["tau"][name], "{name}");
    }
    // J̇ is there and not all zero while the arm moves.
    let jd: Vec<Vec<f64>> = serde_json::from_value(k["jacobian_dot"].clone()).unwrap();
    assert!(jd.iter().flatten().any(|x| x.abs() > 1e-6));
}

/// Collision and distance on the demo scene, against hand geometry:
/// arm_west's links lie at z = 0.1 (forearm cylinder r 0.02 over the
/// table, whose top is z = 0); the drone (r 0.08, z 0.15) is at x = 0.3 at
/// t = 0 and x = -0.3, right above the forearm, at t = 2. The other three
/// arms are turned away (shoulder 2.5 rad); at their initial
/// configurations, arm_east's hand lies over arm_west's stretched one.
#[test]
fn collide_and_distance_follow_the_geometry_and_the_time() {
    let away = r#""others":{"arm_east":{"shoulder":2.5},"arm_north":{"shoulder":2.5},"arm_south":{"shoulder":2.5}}"#;
    let answers = ask(
        &["tests/scenes/arms-touching.toml"],
        &[
            &format!(r#"{{"op":"distance","robot":"arm_west","q":{{}},{away}}}"#),
            &format!(r#"{{"op":"collide","robot":"arm_west","q":{{}},"t":0.0,{away}}}"#),
            &format!(r#"{{"op":"collide","robot":"arm_west","q":{{}},"t":2.0,{away}}}"#),
            r#"{"op":"collide","robot":"arm_west","q":{},"t":0.0}"#,
            r#"{"op":"collide","robot":"arm_west","q":{},"others":{"arm_wrong":{}}}"#,
        ],
    );
    assert_eq!(answers[3]["collision"], true, "{}", answers[3]);
    assert!(
        answers[3]["pairs"]
            .as_array()
            .unwrap()
            .contains(&serde_json::json!(["hand", "arm_east/hand"])),
        "{}",
        answers[3]
    );
    assert!(
        answers[4]["error"]
            .as_str()
            .is_some_and(|e| e.contains("`arm_wrong`")),
        "{}",
        answers[4]
    );
    let d = &answers[0];
    assert!((d["distance"].as_f64().unwrap() - 0.08).abs() < 1e-5, "{d}");
    assert_eq!(d["pair"], serde_json::json!(["fore", "table"]));
    let lower = d["points"][1][2].as_f64().unwrap();
    assert!(
        lower.abs() < 1e-5,
        "the closest point on the table is on its top: {d}"
    );
    assert_eq!(answers[1]["collision"], false, "{}", answers[1]);
    assert_eq!(answers[2]["collision"], true, "{}", answers[2]);
    assert!(
        answers[2]["pairs"]
            .as_array()
            .unwrap()
            .contains(&serde_json::json!(["fore", "drone"])),
        "{}",
        answers[2]
    );
}

/// `ik` answers a solution that `fk` confirms, and says when it cannot.
#[test]
fn ik_solutions_check_out_with_fk() {
    let answers = ask(
        &["--urdf", "scenes/robots/lwr4.urdf"],
        &[
            r#"{"op":"ik","frame":"tool","position":[0.4,0.1,0.6],"quaternion":[1,0,0,0],"restarts":5}"#,
            r#"{"op":"ik","frame":"tool","position":[3,0,0]}"#,
        ],
    );
    let s = &answers[0];
    assert_eq!(s["status"], "converged", "{s}");
    let fk = ask(
        &["--urdf", "scenes/robots/lwr4.urdf"],
        &[&format!(r#"{{"op":"fk","frame":"tool","q":{}}}"#, s["q"])],
    );
    let p: Vec<f64> = serde_json::from_value(fk[0]["position"].clone()).unwrap();
    for (got, want) in p.iter().zip([0.4, 0.1, 0.6]) {
        assert!((got - want).abs() < 1e-6, "{p:?}");
    }
    // quaternion [1, 0, 0, 0] is a half turn about x: the tool's z points down.
    let r: Vec<Vec<f64>> = serde_json::from_value(fk[0]["rotation"].clone()).unwrap();
    assert!((r[2][2] + 1.0).abs() < 1e-6, "{r:?}");
    assert_ne!(answers[1]["status"], "converged", "{}", answers[1]);
}

/// The collision, distance, motion, planning and IK host calls: the probe
/// plugin's answers agree with `gantry query` on the same scene, and its
/// planned path checks out sample by sample.
#[test]
fn plugins_get_collision_planning_and_ik_through_the_host_api() {
    let dir = gantry_tests::scratch_dir("query-host-calculations");
    let scene = gantry_tests::write_scene(
        &dir,
        "arm.toml",
        "[simulation]\nduration = 0.02\n\n[[robot]]\nname = \"arm\"\nurdf = \"@ROBOTS@/lwr4.urdf\"\n\
         initial = { a2 = -0.6, a3 = 1.0 }\n\n\
         [[obstacle]]\nname = \"block\"\nshape = { type = \"box\", size = [0.1, 0.1, 0.1] }\n\
         position = [0.55, 0.13, 0.63]\n\n\
         [[controller]]\nname = \"probe\"\nplugin = \"probe\"\nrobots = [\"arm\"]\n\
         [controller.parameters]\nkinematics_frame = \"tool\"\ncalculations = true\n",
    );
    let (run, report) = gantry_tests::run_scene(&scene, &[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let c = &gantry_tests::controller(&report, "probe")["report"]["calculations"];
    let names = ["a1", "a2", "e1", "a3", "a4", "a5", "a6"];
    let as_map = |q: &serde_json::Value| -> String {
        let q: Vec<f64> = serde_json::from_value(q.clone()).unwrap();
        let map: serde_json::Map<String, serde_json::Value> = names
            .iter()
            .zip(q)
            .map(|(k, v)| ((*k).to_owned(), serde_json::json!(v)))
            .collect();
        serde_json::Value::Object(map).to_string()
    };
    let q = as_map(&c["q"]);
    let answers = ask(
        &[scene.to_str().unwrap()],
        &[
            &format!(r#"{{"op":"collide","q":{q}}}"#),
            &format!(r#"{{"op":"distance","q":{q}}}"#),
            &format!(r#"{{"op":"fk","frame":"tool","q":{q}}}"#),
            &format!(r#"{{"op":"fk","frame":"tool","q":{}}}"#, as_map(&c["ik_q"])),
        ],
    );
    assert_eq!(c["in_collision"], answers[0]["collision"]);
    assert_eq!(c["distance"], answers[1]["distance"]);
    assert_eq!(c["pair"], answers[1]["pair"]);
    // Turning a1 by 0.5 rad sweeps the forearm through the block: the
    // straight motion is refused, the planner goes around it.
    let turned: Vec<f64> = serde_json::from_value(c["turned"].clone()).unwrap();
    let start: Vec<f64> = serde_json::from_value(c["q"].clone()).unwrap();
    let samples: Vec<String> = (0..=50)
        .map(|i| {
            let u = f64::from(i) / 50.0;
            let q: Vec<f64> = start
                .iter()
                .zip(&turned)
                .map(|(a, b)| a + (b - a) * u)
                .collect();
            format!(
                r#"{{"op":"collide","q":{}}}"#,
                as_map(&serde_json::json!(q))
            )
        })
        .collect();
    let refs: Vec<&str> = samples.iter().map(String::as_str).collect();
    let straight_hits = ask(&[scene.to_str().unwrap()], &refs)
        .iter()
        .any(|a| a["collision"] == true);
    assert!(straight_hits, "the test needs the straight motion blocked");
    assert_eq!(c["motion_valid"], false);
    assert_eq!(c["plan_status"], "ExactSolution");
    let waypoints: Vec<Vec<f64>> = serde_json::from_value(c["waypoints"].clone()).unwrap();
    assert_eq!(waypoints.first(), Some(&start));
    assert_eq!(waypoints.last(), Some(&turned));
    assert!(waypoints.len() > 2, "a detour: {waypoints:?}");
    let along: Vec<String> = waypoints
        .windows(2)
        .flat_map(|w| {
            let d = w[0]
                .iter()
                .zip(&w[1])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let steps = (d / 0.01).ceil().max(1.0) as usize;
            (0..=steps).map(move |i| {
                let u = i as f64 / steps as f64;
                let q: Vec<f64> = w[0]
                    .iter()
                    .zip(&w[1])
                    .map(|(a, b)| a + (b - a) * u)
                    .collect();
                q
            })
        })
        .map(|q| {
            format!(
                r#"{{"op":"collide","q":{}}}"#,
                as_map(&serde_json::json!(q))
            )
        })
        .collect();
    let refs: Vec<&str> = along.iter().map(String::as_str).collect();
    assert!(
        ask(&[scene.to_str().unwrap()], &refs)
            .iter()
            .all(|a| a["collision"] == false),
        "the planned path collides"
    );
    assert_eq!(c["ik_outcome"], "Converged");
    let tool = |answer: &serde_json::Value| -> Vec<f64> {
        serde_json::from_value(answer["position"].clone()).unwrap()
    };
    for (a, b) in tool(&answers[2]).iter().zip(tool(&answers[3])) {
        assert!(
            (a - b).abs() < 1e-6,
            "IK solution's tool position {b} vs {a}"
        );
    }
    assert!(
        c["bad_plan"]
            .as_str()
            .unwrap()
            .contains("the goal 1, robot `arm` has 7 joints"),
        "{c}"
    );
}

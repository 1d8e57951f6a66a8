//! Scene files: every shipped scene checks out, and bad scenes and URDFs are
//! refused with the file, line and column, and what was expected.

use gantry_tests::{gantry, repo_root, scratch_dir, write_scene};

const ROBOT: &str = "[[robot]]\nname = \"arm\"\nurdf = \"@ROBOTS@/planar3.urdf\"\n";

/// Checks `body` and returns the error text (asserting exit code 2).
fn refused(name: &str, body: &str) -> String {
    let dir = scratch_dir(&format!("scenes-bad-{name}"));
    let scene = write_scene(&dir, name, body);
    let run = gantry(&["check", scene.to_str().unwrap()]);
    assert_eq!(
        run.code, 2,
        "{name} should be refused; stdout: {}",
        run.stdout
    );
    run.stderr
}

#[test]
fn every_shipped_scene_checks_out() {
    let mut scenes = Vec::new();
    for dir in [repo_root().join("scenes"), repo_root().join("scenes/bench")] {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                scenes.push(path);
            }
        }
    }
    assert!(scenes.len() >= 2);
    for scene in scenes {
        let run = gantry(&["check", scene.to_str().unwrap()]);
        assert_eq!(run.code, 0, "{}: {}", scene.display(), run.stderr);
        assert!(run.stdout.contains(": ok"), "{}", run.stdout);
    }
    // Scenes on published models that are not in the repository: they
    // check out where the model is installed (its package found through
    // ROS_PACKAGE_PATH), else they are refused with the way to fix it.
    for entry in std::fs::read_dir(repo_root().join("scenes/external")).unwrap() {
        let scene = entry.unwrap().path();
        let run = gantry(&["check", scene.to_str().unwrap()]);
        let missing = run.stderr.contains("cannot find")
            && run.stderr.contains("add the folder that holds")
            && run.stderr.contains("--package-path or ROS_PACKAGE_PATH");
        assert!(
            (run.code == 0 && run.stdout.contains(": ok")) || (run.code == 2 && missing),
            "{}: {}{}",
            scene.display(),
            run.stdout,
            run.stderr
        );
    }
}

#[test]
fn a_typo_is_reported_with_line_and_column() {
    let e = refused("typo.toml", &format!("{ROBOT}positon = [0, 0, 0]\n"));
    assert!(
        e.contains("typo.toml:1:1") || e.contains("typo.toml:4:1"),
        "{e}"
    );
    assert!(e.contains("unknown field `positon`"), "{e}");
}

#[test]
fn a_wrong_type_is_reported_with_line_and_column() {
    let e = refused("type.toml", "[simulation]\ndt = \"fast\"\n");
    assert!(e.contains("type.toml:2:6"), "{e}");
    assert!(
        e.contains("invalid type: string \"fast\", expected f64"),
        "{e}"
    );
}

#[test]
fn inconsistent_scenes_name_the_culprit() {
    let cases = [
        (
            "unknown-robot.toml",
            format!("{ROBOT}\n[[controller]]\nname = \"c\"\nplugin = \"sine\"\nrobots = [\"arms\"]\n"),
            vec!["unknown-robot.toml:8:11", "lists robot `arms`, which the scene does not define"],
        ),
        (
            "two-controllers.toml",
            format!(
                "{ROBOT}\n[[controller]]\nname = \"a\"\nplugin = \"sine\"\nrobots = [\"arm\"]\n\n\
                 [[controller]]\nname = \"b\"\nplugin = \"sine\"\nrobots = [\"arm\"]\n"
            ),
            vec!["two-controllers.toml:13:11", "already controlled by `a`"],
        ),
        (
            "duplicate.toml",
            format!("{ROBOT}\n[[obstacle]]\nname = \"arm\"\nshape = {{ type = \"sphere\", radius = 0.1 }}\n"),
            vec!["duplicate.toml:6:8", "the name `arm` is already used at", "duplicate.toml:2:8"],
        ),
        (
            "joint.toml",
            format!("{ROBOT}initial = {{ sholder = 0.1 }}\n"),
            vec!["joint.toml:4:11", "no actuated joint `sholder`", "shoulder, elbow, wrist"],
        ),
        (
            "limits.toml",
            format!("{ROBOT}initial = {{ shoulder = 3.0 }}\n"),
            vec!["limits.toml:4:11", "outside its limits [-2.6, 2.6]"],
        ),
        (
            "missing-urdf.toml",
            "[[robot]]\nname = \"arm\"\nurdf = \"nowhere.urdf\"\n".to_owned(),
            vec!["missing-urdf.toml:3:8", "robot `arm`", "nowhere.urdf: cannot read"],
        ),
        (
            "trajectory.toml",
            "[[obstacle]]\nname = \"o\"\nshape = { type = \"sphere\", radius = 0.1 }\n[obstacle.trajectory]\n\
             waypoints = [{ t = 1.0 }, { t = 0.5 }]\n"
                .to_owned(),
            vec!["trajectory.toml:", "waypoint 2 has time 0.5", "strictly increasing"],
        ),
        (
            "shape.toml",
            "[[obstacle]]\nname = \"o\"\nshape = { type = \"sphere\", radius = -1 }\n".to_owned(),
            vec!["shape.toml:", "shape sizes must be from 0.000001 to 10000 m"],
        ),
        (
            "robot-trajectory.toml",
            format!("{ROBOT}[robot.trajectory]\nwaypoints = [{{ t = 0.0 }}, {{ t = 1.0, q = {{ elbow = 9.0 }} }}]\n"),
            vec!["robot-trajectory.toml:4:1", "trajectory value 9 of joint `elbow` is outside its limits"],
        ),
        (
            "robot-trajectory-times.toml",
            format!("{ROBOT}[robot.trajectory]\nwaypoints = [{{ t = 1.0 }}, {{ t = 1.0 }}]\n"),
            vec!["robot-trajectory-times.toml:4:1", "robot `arm` trajectory: times must increase"],
        ),
        (
            "driven-twice.toml",
            format!(
                "{ROBOT}[robot.trajectory]\nwaypoints = [{{ t = 0.0 }}]\n\n\
                 [[controller]]\nname = \"c\"\nplugin = \"sine\"\nrobots = [\"arm\"]\n"
            ),
            vec!["driven-twice.toml:10:11", "follows its scene `trajectory`"],
        ),
        (
            "task-check-link.toml",
            format!("{ROBOT}\n[[task_check]]\nrobots = [\"arm\"]\nlink = \"tip\"\npath = \"p\"\n"),
            vec!["task-check-link.toml:7:8", "robot `arm` has no link `tip`"],
        ),
        (
            "task-check-curve.toml",
            format!("{ROBOT}\n[[task_check]]\nrobots = [\"arm\"]\nlink = \"tool_tip\"\n"),
            vec!["task-check-curve.toml:5:1", "one of a `circle`, a `path` or a `point`"],
        ),
        (
            "balance-fixed.toml",
            format!("{ROBOT}\n[[balance_check]]\nrobot = \"arm\"\nfeet = [\"tool_tip\"]\n"),
            vec!["balance-fixed.toml:6:9", "needs a floating-base robot"],
        ),
        (
            "balance-sole.toml",
            "[[robot]]\nname = \"nao\"\nurdf = \"@ROBOTS@/nao_like.urdf\"\nfloating_base = true\n\n[[balance_check]]\nrobot = \"nao\"\nfeet = [\"l_sole\"]\n".to_owned(),
            vec!["balance-sole.toml:8:9", "link `l_sole` of robot `nao` has no collision box"],
        ),
        (
            "balance-robot.toml",
            format!("{ROBOT}\n[[balance_check]]\nrobot = \"nao\"\nfeet = [\"l_foot\"]\n"),
            vec!["balance-robot.toml:6:9", "robot `nao`, which the scene does not define"],
        ),
        (
            "push-robot.toml",
            format!("{ROBOT}\n[[push]]\nrobot = \"nao\"\nlink = \"tool_tip\"\nforce = [1, 0, 0]\nat = 1.0\n"),
            vec!["push-robot.toml:6:9", "`push` names robot `nao`, which the scene does not define"],
        ),
        (
            "push-link.toml",
            format!("{ROBOT}\n[[push]]\nrobot = \"arm\"\nlink = \"tip\"\nforce = [1, 0, 0]\nat = 1.0\n"),
            vec!["push-link.toml:7:8", "robot `arm` has no link `tip`"],
        ),
        (
            "push-time.toml",
            format!("{ROBOT}\n[[push]]\nrobot = \"arm\"\nlink = \"tool_tip\"\nforce = [1, 0, 0]\nat = -1.0\n"),
            vec!["push-time.toml:9:6", "`at` must be a time ≥ 0 s, not -1"],
        ),
        (
            "push-duration.toml",
            format!("{ROBOT}\n[[push]]\nrobot = \"arm\"\nlink = \"tool_tip\"\nforce = [1, 0, 0]\nat = 1.0\nduration = 0\n"),
            vec!["push-duration.toml:10:12", "`duration` must be a positive number of seconds"],
        ),
        ("dt.toml", "[simulation]\ndt = 0.0\n".to_owned(), vec!["dt.toml:2:6", "`dt` must be a positive number"]),
    ];
    for (name, body, expected) in cases {
        let e = refused(name, &body);
        for part in expected {
            assert!(e.contains(part), "{name}: expected `{part}` in: {e}");
        }
    }
}

#[test]
fn a_bad_urdf_names_the_file_and_element() {
    let dir = scratch_dir("scenes-urdf");
    let urdf = dir.join("broken.urdf");
    std::fs::write(
        &urdf,
        "<robot name=\"r\"><link name=\"a\"/><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/>\
         <child link=\"ghost\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/></joint></robot>",
    )
    .unwrap();
    std::fs::write(
        dir.join("not-xml.urdf"),
        "<robot name=\"r\"><link name=\"a\">",
    )
    .unwrap();
    for (file, expected) in [
        (
            "broken.urdf",
            "<joint name=\"j\"> refers to link `ghost`, which is not defined",
        ),
        ("not-xml.urdf", "not a valid URDF"),
    ] {
        let scene = write_scene(
            &dir,
            "scene.toml",
            &format!("[[robot]]\nname = \"r\"\nurdf = \"{file}\"\n"),
        );
        let run = gantry(&["check", scene.to_str().unwrap()]);
        assert_eq!(run.code, 2);
        assert!(
            run.stderr.contains(file) && run.stderr.contains(expected),
            "{file}: {}",
            run.stderr
        );
    }
}

#[test]
fn a_broken_collision_mesh_is_reported_with_its_file_and_link() {
    let dir = scratch_dir("scenes-mesh");
    std::fs::write(dir.join("junk.stl"), "solid nothing\nthis is not a facet\n").unwrap();
    std::fs::write(
        dir.join("meshy.urdf"),
        "<robot name=\"r\"><link name=\"shell\"><collision><geometry>\
         <mesh filename=\"junk.stl\"/></geometry></collision></link></robot>",
    )
    .unwrap();
    let scene = write_scene(
        &dir,
        "scene.toml",
        "[[robot]]\nname = \"r\"\nurdf = \"meshy.urdf\"\n",
    );
    let run = gantry(&["check", scene.to_str().unwrap()]);
    assert_eq!(run.code, 2, "{}", run.stdout);
    for part in [
        "robot `r`",
        "meshy.urdf",
        "<link name=\"shell\"> <collision>",
        "junk.stl",
    ] {
        assert!(run.stderr.contains(part), "{part}: {}", run.stderr);
    }
}

#[test]
fn bad_parameters_are_refused_before_anything_runs() {
    let dir = scratch_dir("scenes-params");
    let body = format!(
        "{ROBOT}\n[[controller]]\nname = \"c\"\nplugin = \"sine\"\nrobots = [\"arm\"]\n[controller.parameters]\namplitude = 99.0\n"
    );
    let scene = write_scene(&dir, "params.toml", &body);
    let run = gantry(&["run", scene.to_str().unwrap()]);
    assert_eq!(run.code, 2);
    assert!(run.stderr.contains("params.toml:"), "{}", run.stderr);
    assert!(
        run.stderr
            .contains("parameter `amplitude` = 99 is outside its range [0, 10]"),
        "{}",
        run.stderr
    );
}

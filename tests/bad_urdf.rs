//! Every malformed robot description gets its own clear error naming the
//! element and the fix — and never a panic.

use std::path::Path;
use tsm_testbed::model::Model;
use tsm_testbed::model::urdf::parse_chain;

/// A 2R arm whose pieces the tests replace.
fn arm(joint1_type: &str, link2_inertial: &str, extra: &str) -> String {
    format!(
        r#"<robot name="t">
  <link name="base"/>
  <joint name="j1" type="{joint1_type}">
    <parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>
  <link name="l2">{link2_inertial}</link>
  {extra}
</robot>"#
    )
}

const GOOD_INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

fn err(text: &str) -> String {
    parse_chain(text).expect_err("must be rejected").to_string()
}

fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "error message {msg:?} should mention {p:?}");
    }
}

#[test]
fn the_test_arm_itself_is_valid() {
    let chain = parse_chain(&arm("revolute", GOOD_INERTIAL, "")).unwrap();
    assert_eq!(chain.dof(), 2);
}

#[test]
fn missing_file_names_the_file() {
    let e = Model::from_urdf(Path::new("robots/no_such_robot.urdf"), None).unwrap_err();
    assert_mentions(
        &e.to_string(),
        &["robots/no_such_robot.urdf", "cannot read", "fix:"],
    );
}

#[test]
fn malformed_xml() {
    assert_mentions(
        &err("<robot name='x'><link name='a'></robot>"),
        &["not valid URDF", "fix:"],
    );
    // A scenario passed as --urdf was "truncated … restore the rest up to </robot>".
    let scenario = std::fs::read_to_string("scenarios/default.toml").unwrap();
    assert_mentions(&err(&scenario), &["not a URDF", "--scenario"]);
}

/// Issue 8: a truncated URDF said only "No elements found", with no line.
#[test]
fn truncated_urdf_names_its_last_line() {
    let full = std::fs::read_to_string("robots/scara.urdf").unwrap();
    let cut = &full[..full.len() / 2];
    let last = cut.lines().count();
    assert_mentions(
        &err(cut),
        &[&format!("line {last} (the last)"), "truncated", "</robot>"],
    );
    assert_mentions(&err("  \n"), &["the file is empty"]);
}

/// Issue 8: a revolute (or prismatic) joint without <limit> got limits
/// [0, 0] and failed later as an IK residual. The URDF spec requires
/// <limit> there: it is refused, naming the joint and the fix.
#[test]
fn joint_without_limit_is_refused_with_the_fix() {
    let text = arm("revolute", GOOD_INERTIAL, "").replacen(
        r#"<limit lower="-1" upper="1" effort="10" velocity="1"/>"#,
        "",
        1,
    );
    assert_mentions(
        &err(&text),
        &[
            "joint \"j1\" <limit>",
            "revolute",
            "URDF spec requires",
            "<limit lower=",
            "continuous",
        ],
    );
    let prismatic = arm("prismatic", GOOD_INERTIAL, "").replacen(
        r#"<limit lower="-1" upper="1" effort="10" velocity="1"/>"#,
        r#"<limit lower="0.2" upper="0.2" effort="10" velocity="1"/>"#,
        1,
    );
    assert_mentions(&err(&prismatic), &["joint \"j1\" <limit>", "prismatic"]);
    // A continuous joint needs no <limit>.
    let cont = arm("continuous", GOOD_INERTIAL, "").replacen(
        r#"<limit lower="-1" upper="1" effort="10" velocity="1"/>"#,
        "",
        1,
    );
    assert_eq!(parse_chain(&cont).unwrap().dof(), 2);
}

#[test]
fn floating_and_planar_joints_are_unsupported() {
    for t in ["floating", "planar"] {
        let msg = err(&arm(t, GOOD_INERTIAL, ""));
        assert_mentions(
            &msg,
            &[
                "joint \"j1\"",
                "not supported",
                "revolute, continuous, prismatic or fixed",
            ],
        );
    }
}

/// A xacro file is not URDF until expanded: the XML parser would drop its
/// macros and report whatever is left.
#[test]
fn xacro_files_are_refused_with_how_to_expand_them() {
    let text = arm(
        "revolute",
        GOOD_INERTIAL,
        r#"<xacro:property name="len" value="0.3"/>"#,
    )
    .replacen(
        "<robot name=\"t\">",
        "<robot name=\"t\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">",
        1,
    );
    assert_mentions(
        &err(&text),
        &["line 13", "<xacro:property", "xacro file", "expand it"],
    );
}

/// A mimic joint is coupled to another, not a degree of freedom: taken as
/// one, every model and plant here would be of another robot.
#[test]
fn mimic_joints_are_unsupported() {
    let text = arm("revolute", GOOD_INERTIAL, "").replacen(
        r#"<origin xyz="0.4 0 0"/>"#,
        r#"<origin xyz="0.4 0 0"/><mimic joint="j1" multiplier="2"/>"#,
        1,
    );
    assert!(text.contains("<mimic"));
    assert_mentions(
        &err(&text),
        &[
            "joint \"j2\" <mimic>",
            "mimics joint \"j1\"",
            "not supported",
            "type=\"fixed\"",
        ],
    );
}

#[test]
fn branching_tree_is_rejected() {
    let extra = r#"<joint name="j3" type="revolute"><parent link="l1"/><child link="l3"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
        <link name="l3"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#;
    assert_mentions(
        &err(&arm("revolute", GOOD_INERTIAL, extra)),
        &["link \"l1\"", "branches", "j2", "j3"],
    );
}

#[test]
fn a_fixed_side_branch_is_fine() {
    let extra = r#"<joint name="cam" type="fixed"><parent link="l1"/><child link="camera"/></joint><link name="camera"/>"#;
    assert_eq!(
        parse_chain(&arm("revolute", GOOD_INERTIAL, extra)).unwrap().dof(),
        2
    );
}

#[test]
fn loop_is_rejected() {
    let extra = r#"<joint name="back" type="fixed"><parent link="l2"/><child link="l1"/></joint>"#;
    assert_mentions(
        &err(&arm("revolute", GOOD_INERTIAL, extra)),
        &["joint \"back\"", "loop"],
    );
}

#[test]
fn missing_link_is_named() {
    let extra = r#"<joint name="j3" type="fixed"><parent link="l2"/><child link="ghost"/></joint>"#;
    assert_mentions(
        &err(&arm("revolute", GOOD_INERTIAL, extra)),
        &["joint \"j3\"", "\"ghost\"", "no <link"],
    );
}

#[test]
fn disconnected_links_are_rejected() {
    assert_mentions(
        &err(&arm("revolute", GOOD_INERTIAL, r#"<link name="stray"/>"#)),
        &["no parent joint", "stray"],
    );
}

#[test]
fn zero_and_negative_mass_are_rejected() {
    let neg = r#"<inertial><mass value="-1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;
    assert_mentions(
        &err(&arm("revolute", neg, "")),
        &["link \"l2\"", "<mass value>", "positive mass"],
    );
    let zero = r#"<inertial><mass value="0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;
    assert_mentions(
        &err(&arm("revolute", zero, "")),
        &["link \"l2\"", "positive mass"],
    );
    // A moving link with no inertial at all, and nothing fixed to it.
    assert_mentions(
        &err(&arm("revolute", "", "")),
        &["link \"l2\"", "zero mass", "j2"],
    );
}

#[test]
fn inertia_not_positive_definite_is_rejected() {
    let bad = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0.02" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;
    assert_mentions(
        &err(&arm("revolute", bad, "")),
        &["link \"l2\"", "not positive semi-definite", "-1.000000e-2"],
    );
}

/// QA: a point-mass flange or payload link (mass, inertia all zero) or a
/// slender rod (one principal moment zero) fixed to a moving link was
/// refused as "not positive definite", though the body it joins is a rigid
/// body. It is accepted there, its mass merged into the body (the mass
/// matrix is that of the arm with the point mass added: checked against
/// the same arm with the mass folded into l2 by hand); alone on a moving
/// body it is refused, naming the body's links.
#[test]
fn point_mass_and_rod_links_are_accepted_fixed_to_a_rigid_body_only() {
    let point = r#"<link name="flange"><inertial><origin xyz="0.2 0 0"/><mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="f" type="fixed"><parent link="l2"/><child link="flange"/></joint>"#;
    let with_point =
        parse_chain(&arm("revolute", GOOD_INERTIAL, point)).expect("a point mass on a rigid body");
    // The same mass as part of l2's own inertial: m = 1.5 at x = 0.5·0.2/1.5,
    // the inertia about the new centre by the parallel-axis theorem.
    let (m, x) = (1.5, 0.2 * 0.5 / 1.5);
    let izz = 0.01 + 1.0 * x * x + 0.5 * (0.2 - x) * (0.2 - x);
    let iyy = izz;
    let folded = format!(
        r#"<inertial><origin xyz="{x} 0 0"/><mass value="{m}"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>"#
    );
    let by_hand = parse_chain(&arm("revolute", &folded, "")).unwrap();
    let (a, b) = (Model::joint_space(with_point), Model::joint_space(by_hand));
    for q in [[0.0, 0.0], [0.3, -0.7], [-1.0, 0.9]] {
        let (ma, mb) = (a.mass_matrix(&q), b.mass_matrix(&q));
        assert!((&ma - &mb).abs().max() < 1e-12, "{ma} vs {mb}");
    }
    let rod = r#"<link name="rod"><inertial><mass value="0.2"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="r" type="fixed"><parent link="l2"/><child link="rod"/></joint>"#;
    assert!(parse_chain(&arm("revolute", GOOD_INERTIAL, rod)).is_ok());
    // Alone on a moving body: refused, the body's links named.
    let alone =
        r#"<inertial><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#;
    assert_mentions(
        &err(&arm("revolute", alone, "")),
        &[
            "joint \"j2\" (links l2)",
            "point mass or a slender rod alone",
            "real shape",
        ],
    );
}

#[test]
fn inertia_breaking_triangle_inequality_is_rejected() {
    let bad = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.05"/></inertial>"#;
    assert_mentions(
        &err(&arm("revolute", bad, "")),
        &["link \"l2\"", "triangle inequality"],
    );
}

#[test]
fn non_finite_numbers_are_rejected() {
    let bad = r#"<inertial><mass value="NaN"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;
    assert_mentions(&err(&arm("revolute", bad, "")), &["link \"l2\"", "finite"]);
}

#[test]
fn zero_axis_is_rejected() {
    let text =
        arm("revolute", GOOD_INERTIAL, "").replacen("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>", 1);
    assert_mentions(&err(&text), &["joint \"j1\" <axis xyz>", "no direction"]);
}

#[test]
fn unknown_tool_link_lists_the_links() {
    let chain = parse_chain(&arm("revolute", GOOD_INERTIAL, "")).unwrap();
    let e = Model::new(chain, Some("gripper")).unwrap_err().to_string();
    assert_mentions(&e, &["no link \"gripper\"", "base", "l1", "l2"]);
}

#[test]
fn four_joint_robot_has_no_square_task() {
    let extra = r#"<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
        <link name="l3"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
        <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
        <link name="l4"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#;
    let chain = parse_chain(&arm("revolute", GOOD_INERTIAL, extra)).unwrap();
    assert_mentions(
        &Model::new(chain, None).unwrap_err().to_string(),
        &["4 joints", "m = n"],
    );
}

#[test]
fn negative_dry_friction() {
    let text = arm("revolute", GOOD_INERTIAL, "").replacen(
        r#"<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/>
  </joint>"#,
        r#"<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/>
    <dynamics friction="-0.2"/>
  </joint>"#,
        1,
    );
    assert_mentions(&err(&text), &["joint \"j1\" <dynamics friction>", "-0.2", "fix:"]);
}

#[test]
fn non_positive_collision_size() {
    let dir = std::env::temp_dir().join(format!("tsm-badcoll-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.urdf");
    let text = arm(
        "revolute",
        &format!(r#"{GOOD_INERTIAL}<collision><geometry><box size="0.1 0 0.1"/></geometry></collision>"#),
        "",
    );
    std::fs::write(&path, &text).unwrap();
    let chain = parse_chain(&text).unwrap();
    let e = tsm_testbed::model::urdf::load_collisions(&path, &chain).unwrap_err();
    assert_mentions(
        &e.to_string(),
        &["bad.urdf", "link \"l2\" <collision>", "size", "fix:"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A number the URDF reader cannot take (a word, the wrong count, an empty
/// value) or an unknown joint type is named by its line, element and
/// attribute, with the count it needs — not only the XML parser's
/// "invalid float literal", which names nothing.
#[test]
fn unreadable_numbers_and_joint_types_name_their_line_and_attribute() {
    let good = arm("revolute", GOOD_INERTIAL, "");
    let line_of = |needle: &str| {
        good.lines()
            .position(|l| l.contains(needle))
            .expect("the test arm has it")
            + 1
    };
    let cases = [
        (
            r#"<origin xyz="0.4 0 0"/>"#,
            r#"<origin xyz="0.4 0"/>"#,
            vec![
                r#"<origin xyz="0.4 0">"#,
                "xyz needs 3 numbers, found 2",
                "e.g. xyz=",
            ],
        ),
        (
            r#"<mass value="1"/><inertia ixx="0.01""#,
            r#"<mass value="1"/><inertia ixx="heavy""#,
            vec![
                r#"<inertia ixx="heavy">"#,
                "\"heavy\" is not a number",
                "write one number",
            ],
        ),
        (
            r#"effort="10" velocity="1"/>
  </joint>
  <link name="l1">"#,
            r#"effort="" velocity="1"/>
  </joint>
  <link name="l1">"#,
            vec![r#"<limit effort="">"#, "effort needs 1 number, found 0"],
        ),
        (
            r#"<joint name="j2" type="revolute">"#,
            r#"<joint name="j2" type="hinge">"#,
            vec![
                r#"<joint type="hinge">"#,
                "not a URDF joint type",
                "revolute, continuous, prismatic",
            ],
        ),
    ];
    // QA: a misspelt attribute is named by its line too, and the line is
    // the same whatever ends the lines: LF, CR LF, or CR alone (classic Mac
    // OS, which XML reads as line ends too), where every error said line 1.
    let typo = (r#"lower="-1""#, r#"lowr="-1""#, vec!["`lowr`"]);
    for (from, to, parts) in cases.into_iter().chain([typo]) {
        assert!(good.contains(from), "the test arm has no {from:?}");
        let line = line_of(from.lines().next().unwrap());
        for ends in ["\n", "\r\n", "\r"] {
            let text = good.replacen(from, to, 1).replace('\n', ends);
            let msg = err(&text);
            assert_mentions(&msg, &[&format!("line {line}: ")]);
            assert_mentions(&msg, &parts);
            assert_mentions(&msg, &["fix:"]);
        }
    }
}

/// A NaN joint limit is called what it is, not "above" the other limit.
#[test]
fn a_nan_limit_is_named_as_such() {
    let text = arm("revolute", GOOD_INERTIAL, "").replacen(r#"lower="-1""#, r#"lower="nan""#, 1);
    assert_mentions(
        &err(&text),
        &["joint \"j1\" <limit>", "NaN is not a joint limit", "fix:"],
    );
}

/// A chain of 20 000 fixed links after the arm's last joint (a generated
/// URDF): the moving-subtree test recursed once per link and overflowed the
/// stack (a test thread has 2 MB; the main thread crashed at 50 000). It is
/// read, and the tool point is where the offsets add up to (closed form).
#[test]
fn a_deep_chain_of_fixed_links_is_read_without_recursion() {
    let links = 20_000;
    let mut extra = String::new();
    let mut parent = "l2".to_string();
    for k in 0..links {
        extra += &format!(
            "<joint name=\"f{k}\" type=\"fixed\"><parent link=\"{parent}\"/><child link=\"c{k}\"/><origin xyz=\"1e-5 0 0\"/></joint><link name=\"c{k}\"/>\n"
        );
        parent = format!("c{k}");
    }
    let text = arm("revolute", GOOD_INERTIAL, &extra);
    let model = Model::from_urdf_text(&text, None).expect("a deep chain is a valid robot");
    assert_eq!(model.chain.frames.len(), 3 + links);
    assert_eq!(model.tool.link, format!("c{}", links - 1));
    // At q = 0: the elbow 0.4 m out along x, then 20 000 × 10 µm = 0.2 m.
    let p = model.tool_point(&[0.0, 0.0]);
    assert!(
        (p.x - 0.6).abs() < 1e-9 && p.y.abs() < 1e-12 && p.z.abs() < 1e-12,
        "{p:?}"
    );
}

/// Two joints with one name made reports that cannot be read ("elbow 0.0 %
/// …; elbow 99.8 %"); refused as two links with one name are.
#[test]
fn two_joints_with_one_name_are_refused() {
    let text = arm("revolute", GOOD_INERTIAL, "").replacen("name=\"j2\"", "name=\"j1\"", 1);
    assert_mentions(
        &err(&text),
        &["joint \"j1\"", "two joints have this name", "unique"],
    );
}

/// effort/velocity: 0 is "not given" (what a continuous joint without
/// <limit> reads as), so no limit; negative or NaN was read as no limit
/// too, in silence: refused.
#[test]
fn negative_or_nan_effort_and_velocity_are_refused_and_zero_is_no_limit() {
    // j1's limit (the first) with `attr` = v.
    let with = |attr: &str, v: &str| {
        let from = if attr == "effort" {
            "effort=\"10\""
        } else {
            "velocity=\"1\""
        };
        arm("revolute", GOOD_INERTIAL, "").replacen(from, &format!("{attr}=\"{v}\""), 1)
    };
    for attr in ["effort", "velocity"] {
        for v in ["-30", "nan"] {
            assert_mentions(
                &err(&with(attr, v)),
                &["joint \"j1\"", &format!("<limit {attr}>"), "≥ 0"],
            );
        }
        let chain = parse_chain(&with(attr, "0")).expect("0 = no limit");
        let j = &chain.links[0].joint;
        assert_eq!(if attr == "effort" { j.effort } else { j.velocity }, None);
        assert_eq!(
            chain.links[1].joint.effort,
            Some(10.0),
            "the other joint keeps its limit"
        );
    }
}

/// Two ends of the tree on the last moving link (a camera and a tool):
/// the default tool point was whichever came last in the file. Refused,
/// naming both; naming one works, in either order of the file.
#[test]
fn an_ambiguous_default_tool_link_is_refused_naming_the_candidates() {
    let leaf = |name: &str, x: f64| {
        format!(
            "<joint name=\"to_{name}\" type=\"fixed\"><parent link=\"l2\"/><child link=\"{name}\"/><origin xyz=\"{x} 0 0\"/></joint><link name=\"{name}\"/>"
        )
    };
    for extra in [
        format!("{}{}", leaf("camera", 0.1), leaf("tool", 0.3)),
        format!("{}{}", leaf("tool", 0.3), leaf("camera", 0.1)),
    ] {
        let text = arm("revolute", GOOD_INERTIAL, &extra);
        let e = Model::from_urdf_text(&text, None).unwrap_err().to_string();
        assert_mentions(&e, &["ambiguous", "camera", "tool", "[plant] tool = "]);
        let model = Model::from_urdf_text(&text, Some("tool")).unwrap();
        let p = model.tool_point(&[0.0, 0.0]);
        assert!((p.x - 0.7).abs() < 1e-12, "{p:?}");
    }
    // One fixed end after the last link is the default, as before.
    let model = Model::from_urdf_text(&arm("revolute", GOOD_INERTIAL, &leaf("tool", 0.3)), None).unwrap();
    assert_eq!(model.tool.link, "tool");
}

/// The URDF reader's "missing field `velocity`" / "duplicate field
/// `inertial`" named no element (only "<robot>"), with a fix about joints:
/// now the line and the element, and what to add or merge.
#[test]
fn missing_and_duplicate_urdf_fields_name_their_line_and_element() {
    let good = arm("revolute", GOOD_INERTIAL, "");
    let line_of = |text: &str, needle: &str| {
        text.lines()
            .position(|l| l.contains(needle))
            .expect("in the text")
            + 1
    };
    let no_velocity = good.replacen(" velocity=\"1\"", "", 1);
    assert_mentions(
        &err(&no_velocity),
        &[
            &format!("line {}: <limit>", line_of(&no_velocity, "<limit")),
            "no velocity=",
        ],
    );
    let partial = good.replacen(" ixy=\"0\"", "", 1);
    assert_mentions(
        &err(&partial),
        &[
            &format!("line {}: <inertia>", line_of(&partial, "ixx")),
            "no ixy=",
        ],
    );
    let two = arm("revolute", &format!("{GOOD_INERTIAL}\n{GOOD_INERTIAL}"), "");
    assert_mentions(
        &err(&two),
        &[
            &format!("line {}: <link>", line_of(&two, "<link name=\"l2\"")),
            "<inertial> twice",
            "merge the two into one for the link's whole mass",
        ],
    );
    // QA: every duplicate's fix spoke of <inertial>.
    let two_limits = arm("revolute", GOOD_INERTIAL, "").replacen(
        r#"<limit lower="-1" upper="1" effort="10" velocity="1"/>"#,
        r#"<limit lower="-1" upper="1" effort="10" velocity="1"/><limit lower="-2" upper="2" effort="10" velocity="1"/>"#,
        1,
    );
    let e = err(&two_limits);
    assert_mentions(&e, &["<limit> twice", "keep one <limit>"]);
    assert!(!e.contains("inertial"), "{e}");
    let no_mass = arm(
        "revolute",
        r#"<inertial><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#,
        "",
    );
    assert_mentions(&err(&no_mass), &["<inertial> has no <mass>"]);
}

/// Text after the closing </robot> was dropped by the XML reader without a
/// word: two URDFs concatenated loaded as the first robot. It is refused,
/// naming its line; trailing comments and blank lines stay accepted.
#[test]
fn content_after_the_robot_is_refused_by_line() {
    let scara = std::fs::read_to_string("robots/scara.urdf").unwrap();
    let rrp = std::fs::read_to_string("robots/rrp.urdf").unwrap();
    let both = format!("{scara}{rrp}");
    let line = scara.lines().count() + 1;
    assert_mentions(
        &err(&both),
        &[
            &format!("line {line} "),
            "more after the closing </robot>",
            "fix:",
        ],
    );
    let junk = arm("revolute", GOOD_INERTIAL, "") + "\ngarbage <<< not xml\n";
    assert_mentions(&err(&junk), &["`garbage <<< not xml`", "</robot>"]);
    let fine = arm("revolute", GOOD_INERTIAL, "") + "\n  <!-- generated -->\n\n<!-- twice -->\n";
    assert_eq!(parse_chain(&fine).unwrap().dof(), 2);
}

/// QA: joints whose links loop among themselves, cut off from the base (a
/// mistyped parent name), were "the robot has no revolute, continuous or
/// prismatic joint" with the fix "add at least one moving joint". The loop
/// and the cut-off links are named, and the base.
#[test]
fn a_loop_cut_off_from_the_base_is_named() {
    let inertial = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;
    let text = format!(
        r#"<robot name="cyc">
  <link name="world"/>
  <link name="a">{inertial}</link>
  <link name="b">{inertial}</link>
  <joint name="j1" type="revolute"><parent link="b"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#
    );
    let msg = err(&text);
    assert_mentions(
        &msg,
        &[
            "2 links are not connected to the base link \"world\"",
            "j2 → j1 form a loop",
            "cut off: a, b",
        ],
    );
    assert!(!msg.contains("no revolute"), "{msg}");
}

/// The tester's misspellings, each of which urdf-rs's serde parse skipped,
/// loading the default in its place (lower 0, upper 0, rpy 0, a zero
/// origin, axis (1, 0, 0)) with no word. Each spelled right changes the
/// chain (so the name matters); misspelled, it is refused, naming the line,
/// the element with its joint, the unknown name, and the spec name meant.
#[test]
fn misspelled_urdf_names_are_refused_with_the_name_meant() {
    let good = arm("revolute", GOOD_INERTIAL, "");
    let j2 = |chain: &tsm_testbed::model::Chain| chain.links[1].joint.clone();
    let plain = j2(&parse_chain(&good).unwrap());
    // (right, misspelled, where, the unknown name, the suggestion)
    let cases = [
        (
            r#"<limit lower="-2.6" upper="2.6" effort="10" velocity="1"/>"#,
            r#"<limit lowr="-2.6" upper="2.6" effort="10" velocity="1"/>"#,
            "joint \"j2\" <limit>",
            "`lowr`",
            "did you mean `lower`?",
        ),
        (
            r#"<limit lower="-2.6" upper="2.6" effort="10" velocity="1"/>"#,
            r#"<limit lower="-2.6" uper="2.6" effort="10" velocity="1"/>"#,
            "joint \"j2\" <limit>",
            "`uper`",
            "did you mean `upper`?",
        ),
        (
            r#"<origin xyz="0.4 0 0" rpy="0 0 1.0"/>"#,
            r#"<origin xyz="0.4 0 0" rpi="0 0 1.0"/>"#,
            "joint \"j2\" <origin>",
            "`rpi`",
            "did you mean `rpy`?",
        ),
        (
            r#"<origin xyz="0.5 0 0"/>"#,
            r#"<orign xyz="0.5 0 0"/>"#,
            "joint \"j2\"",
            "<orign>",
            "did you mean <origin>?",
        ),
        (
            r#"<axis xyz="0 1 0"/>"#,
            r#"<axsi xyz="0 1 0"/>"#,
            "joint \"j2\"",
            "<axsi>",
            "did you mean <axis>?",
        ),
    ];
    let j2_start = good.find("<joint name=\"j2\"").unwrap();
    let (head, tail) = good.split_at(j2_start);
    let j2_end = tail.find("</joint>").unwrap();
    for (right, wrong, field, name, fix) in cases {
        // Replace j2's element of that kind (its origin, axis or limit).
        let kind = &right[..right.find(' ').unwrap()];
        let at = tail[..j2_end].find(kind).unwrap();
        let len = tail[at..].find("/>").unwrap() + 2;
        let with = |element: &str| format!("{head}{}{element}{}", &tail[..at], &tail[at + len..]);
        let loaded = j2(&parse_chain(&with(right)).unwrap());
        assert_ne!(loaded, plain, "{right} changes nothing: the case tests nothing");
        let e = parse_chain(&with(wrong)).expect_err(wrong);
        let line = with(wrong).lines().position(|l| l.contains(wrong)).unwrap() + 1;
        assert!(e.field.starts_with(&format!("line {line}: ")), "{e}");
        assert!(e.field.ends_with(field), "{e}");
        assert!(e.problem.contains(name), "{e}");
        assert!(e.fix.starts_with(fix), "{e}");
    }
}

/// A name far from every spec name is an extension, not a typo: real
/// robots' URDFs carry many (in Gepetto's example-robot-data: `<material>`
/// inside `<collision>` in tiago and baxter, `command_effort` on anymal's
/// `<limit>`, `<link type="laser">` in pr2, `<contact>` in hyq), and ROS's
/// reader ignores them, as this one does: the chain is the plain arm's.
/// (A first version of the name check refused all of them.)
#[test]
fn names_far_from_the_spec_are_extensions_and_load_as_without_them() {
    let plain = parse_chain(&arm("revolute", GOOD_INERTIAL, "")).unwrap();
    let extended = arm(
        "revolute",
        r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/><density value="7800"/></inertial>
    <contact><lateral_friction value="1"/></contact>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry><material name="grey"/></collision>"#,
        "",
    )
    .replacen(
        r#"effort="10" velocity="1"/>"#,
        r#"effort="10" velocity="1" command_effort="5"/>"#,
        1,
    )
    .replacen("<link name=\"l2\"", "<link name=\"l2\" type=\"laser\"", 1);
    for part in [
        "command_effort",
        "type=\"laser\"",
        "<density",
        "<contact>",
        "<material name=\"grey\"/></collision>",
    ] {
        assert!(extended.contains(part), "{part} in {extended}");
    }
    assert_eq!(parse_chain(&extended).unwrap(), plain);
}

/// A URDF that xacro expanded may keep commented-out macros (talos in
/// example-robot-data): a comment is not a macro, and the file loads.
#[test]
fn a_commented_out_xacro_macro_is_not_a_xacro_file() {
    let plain = parse_chain(&arm("revolute", GOOD_INERTIAL, "")).unwrap();
    let text = arm(
        "revolute",
        GOOD_INERTIAL,
        "<!-- <xacro:gripper name=\"g\"/>\n <xacro:gripper name=\"h\"/> -->",
    );
    assert!(text.contains("<xacro:gripper"));
    assert_eq!(parse_chain(&text).unwrap(), plain);
}

/// `<robotx>` as the root loaded as a robot: serde never looked at its name.
#[test]
fn the_root_element_must_be_robot() {
    let text = arm("revolute", GOOD_INERTIAL, "")
        .replacen("<robot ", "<robotx ", 1)
        .replacen("</robot>", "</robotx>", 1);
    let e = parse_chain(&text).unwrap_err();
    assert!(e.field.contains("<robotx>"), "{e}");
    assert!(e.fix.contains("did you mean <robot>?"), "{e}");
}

/// What the spec leaves open still loads, to the same chain as without it:
/// namespaced names (xmlns:xacro on the root, an attribute of another
/// vocabulary on a joint) and <robot>'s extension children (gazebo,
/// transmission, ros2_control), whatever they hold.
#[test]
fn extensions_and_namespaced_names_still_load() {
    let plain = parse_chain(&arm("revolute", GOOD_INERTIAL, "")).unwrap();
    let extended = arm(
        "revolute",
        GOOD_INERTIAL,
        r#"<gazebo reference="l1"><material>Gazebo/Orange</material><mu1>0.2</mu1></gazebo>
  <transmission name="t1"><type>transmission_interface/SimpleTransmission</type>
    <joint name="j1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="m1"><mechanicalReduction>50</mechanicalReduction></actuator></transmission>
  <ros2_control name="arm" type="system"><hardware><plugin>mock</plugin></hardware></ros2_control>"#,
    )
    .replacen(
        "<robot name=\"t\">",
        "<robot name=\"t\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\" xmlns:vendor=\"urn:vendor\">",
        1,
    )
    .replacen(
        "<joint name=\"j2\" type=\"revolute\">",
        "<joint name=\"j2\" type=\"revolute\" vendor:id=\"7\">",
        1,
    );
    let chain = parse_chain(&extended).unwrap();
    assert_eq!(chain.links, plain.links);
}

/// A link mass of 1e200 kg, or principal moments of 1e200 kg·m², passed the
/// URDF checks and overflowed the dynamics: the run then blamed the
/// scenario's [bounds] ("c4 is NaN", "the mass matrix is not positive
/// definite"). Refused at load, naming the link, the field and the bound;
/// a link at the bounds (1e9 kg, 1e12 kg·m²) still loads.
#[test]
fn link_mass_and_inertia_beyond_physical_bounds_are_refused_at_load() {
    let inertial = |mass: &str, moment: &str| {
        format!(
            r#"<inertial><mass value="{mass}"/><inertia ixx="{moment}" ixy="0" ixz="0" iyy="{moment}" iyz="0" izz="{moment}"/></inertial>"#
        )
    };
    let e = parse_chain(&arm("revolute", &inertial("3e150", "0.01"), "")).unwrap_err();
    assert!(e.field.ends_with("link \"l2\" <inertial> <mass value>"), "{e}");
    assert_mentions(&e.problem, &["3e150 kg", "1e9 kg"]);
    let e = parse_chain(&arm("revolute", &inertial("1", "2e180"), "")).unwrap_err();
    assert!(e.field.ends_with("link \"l2\" <inertial> <inertia>"), "{e}");
    assert_mentions(&e.problem, &["2e180 kg·m²", "1e12 kg·m²"]);
    let heavy = parse_chain(&arm("revolute", &inertial("1e9", "1e12"), "")).unwrap();
    assert_eq!(heavy.links[1].inertia.mass, 1e9);
    // QA: links of 1e-160 kg overflowed M⁻¹, and the run blamed [bounds]
    // and det J (J was regular). Below a nanogram is refused at load.
    let e = parse_chain(&arm("revolute", &inertial("3e-160", "1e-160"), "")).unwrap_err();
    assert!(e.field.ends_with("link \"l2\" <inertial> <mass value>"), "{e}");
    assert_mentions(&e.problem, &["3e-160 kg", "1e-12 kg"]);
    let light = parse_chain(&arm("revolute", &inertial("1e-12", "1e-14"), "")).unwrap();
    assert_eq!(light.links[1].inertia.mass, 1e-12);
}

/// A UTF-16 or binary file passed as the URDF was "cannot read it: stream
/// did not contain valid UTF-8", fix "pass an existing URDF file" — for a
/// file that exists. The message says what the bytes are and how to fix
/// them; the same robot saved as UTF-8 (with or without a byte-order mark)
/// loads.
#[test]
fn a_urdf_that_is_not_utf8_text_is_named_as_such() {
    let dir = std::env::temp_dir().join(format!("bad_urdf_encoding_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string("robots/scara.urdf").unwrap();
    let utf16le: Vec<u8> = text.encode_utf16().flat_map(u16::to_le_bytes).collect();
    let with_bom = [&[0xFF, 0xFE][..], &utf16le].concat();
    let utf8_bom = [&[0xEF, 0xBB, 0xBF][..], text.as_bytes()].concat();
    let binary: Vec<u8> = (0..=255u8).rev().collect();
    // QA: a Latin-1 file (the robot's `§` as the single byte 0xA7) was told
    // to convert from UTF-16, which garbles it; the conversion offered is
    // from what the bytes look like.
    assert!(text.contains('§'), "the shipped URDF has a non-ASCII character");
    let latin1: Vec<u8> = text
        .chars()
        .map(|c| u8::try_from(u32::from(c)).unwrap_or(b'?'))
        .collect();
    for (name, bytes, says, from) in [
        ("utf16_bom.urdf", &with_bom, "UTF-16", "-f UTF-16"),
        ("utf16.urdf", &utf16le, "NUL", "-f UTF-16"),
        ("binary.urdf", &binary, "not UTF-8", "-f UTF-16"),
        ("latin1.urdf", &latin1, "is not UTF-8", "-f ISO-8859-1"),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let e = Model::from_urdf(&path, None).unwrap_err().to_string();
        assert_mentions(
            &e,
            &[
                name,
                says,
                "save it as UTF-8 text",
                from,
                "URDF file rather than a binary file",
            ],
        );
        assert!(!e.contains("pass an existing"), "{e}");
        if name == "latin1.urdf" {
            assert!(!e.contains("UTF-16"), "{e}");
        }
    }
    let path = dir.join("utf8_bom.urdf");
    std::fs::write(&path, utf8_bom).unwrap();
    assert_eq!(Model::from_urdf(&path, None).unwrap().chain.dof(), 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `quat_xyzw` (URDF 1.1) in a file that declares no version 1.1 is dropped
/// by the reader, as urdfdom drops it: the rotation loaded as none. It is
/// refused with the fix; declared, it loads the same rotation as its rpy.
#[test]
fn quat_xyzw_without_urdf_1_1_is_refused_and_with_it_is_the_rotation() {
    let yaw: f64 = 1.0;
    let quat = format!(
        r#"<origin xyz="0.4 0 0" quat_xyzw="0 0 {} {}"/>"#,
        (yaw / 2.0).sin(),
        (yaw / 2.0).cos()
    );
    let with =
        |origin: &str| arm("revolute", GOOD_INERTIAL, "").replacen(r#"<origin xyz="0.4 0 0"/>"#, origin, 1);
    let e = parse_chain(&with(&quat)).unwrap_err();
    assert!(e.field.ends_with("joint \"j2\" <origin>"), "{e}");
    assert_mentions(&e.to_string(), &["`quat_xyzw`", "version=\"1.1\"", "rpy"]);
    let declared = with(&quat).replacen("<robot name=\"t\">", "<robot name=\"t\" version=\"1.1\">", 1);
    let by_quat = *parse_chain(&declared).unwrap().links[1].joint.origin();
    let by_rpy = *parse_chain(&with(r#"<origin xyz="0.4 0 0" rpy="0 0 1"/>"#))
        .unwrap()
        .links[1]
        .joint
        .origin();
    assert!(
        by_quat.rotation.angle_to(&by_rpy.rotation) < 1e-12,
        "{by_quat} vs {by_rpy}"
    );
    assert!(by_quat.rotation.angle() > 0.99, "{by_quat}");
}

/// QA: a typo whose nearest spec name is one the element already has
/// loaded as an extension: `<origin rpy="0 0 0" xpy="0.4 0 0">` (1 edit
/// from the present `rpy`, 2 from the lacking `xyz`) put the elbow at the
/// shoulder, and `ryp` beside `xyz` dropped the rotation. Only the names
/// the element lacks are candidates; a swap of two letters is one edit.
#[test]
fn a_typo_is_read_against_the_names_the_element_lacks() {
    let text =
        |origin: &str| arm("revolute", GOOD_INERTIAL, "").replacen("<origin xyz=\"0.4 0 0\"/>", origin, 1);
    assert!(text("X").contains("X"), "the arm has the origin replaced");
    for (origin, meant) in [
        (r#"<origin rpy="0 0 0" xpy="0.4 0 0"/>"#, "xyz"),
        (r#"<origin xyz="0.4 0 0" ryp="0 0 0.3"/>"#, "rpy"),
        (r#"<origin ryp="0 0 0.3"/>"#, "rpy"),
    ] {
        let e = parse_chain(&text(origin)).unwrap_err();
        assert!(
            e.fix.starts_with(&format!("did you mean `{meant}`?")),
            "{origin}: {e}"
        );
    }
}

/// A moving link's massless `<inertial>` is named as what it is, and the
/// fix for a zero mass with inertia does not offer removing `<inertial>`
/// for a body a joint moves (that only gives the zero-mass error): the
/// messages said "neither it nor any link fixed to it has an <inertial>"
/// of a link that had one (all zeros), and "or remove <inertial> for a
/// massless frame" of a moving body.
#[test]
fn a_moving_links_massless_inertial_is_named_and_its_fix_works() {
    let zeros =
        r#"<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#;
    let e = err(&arm("revolute", zeros, ""));
    assert_mentions(
        &e,
        &["\"j2\"", "zero mass", "an all-zero <inertial> counts as none"],
    );
    let e = err(&arm("revolute", "", ""));
    assert_mentions(&e, &["\"j2\"", "zero mass"]);
    let no_mass = r#"<inertial><mass value="0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;
    let e = err(&arm("revolute", no_mass, ""));
    assert_mentions(
        &e,
        &[
            "<mass value>",
            "give the link's real mass",
            "a body a joint moves needs a mass",
        ],
    );
    // The fix that works: a real mass.
    parse_chain(&arm(
        "revolute",
        &no_mass.replace(r#"<mass value="0"/>"#, r#"<mass value="1"/>"#),
        "",
    ))
    .unwrap();
}

/// A joint fixed by equal limits echoes them compactly (`1e16`, not
/// seventeen digits).
#[test]
fn equal_huge_limits_are_echoed_compactly() {
    let text = arm("revolute", GOOD_INERTIAL, "").replacen(
        r#"<limit lower="-1" upper="1""#,
        r#"<limit lower="1e16" upper="1e16""#,
        1,
    );
    let e = err(&text);
    assert_mentions(&e, &["lower = upper = 1e16"]);
}

//! URDF → validated [`Chain`].
//!
//! Accepted: one tree of links, a single path of revolute / continuous /
//! prismatic joints from the root, with fixed joints anywhere (merged into the
//! body they hang from). Rejected, each with an error naming the element and
//! the fix: floating / planar / spherical joints, mimic (coupled) joints,
//! branching or looping trees,
//! joints naming missing links, zero or negative mass, a mass or inertia
//! beyond [`MAX_MASS`] / [`MAX_PRINCIPAL_INERTIA`], inertia that is not
//! positive definite or breaks the triangle inequality, non-finite numbers,
//! and any attribute or element the URDF spec does not define (a misspelled
//! name that the XML reader would skip, loading the default in its place).

use super::chain::{Chain, Inertia, Joint, JointKind, Link, LinkFrame};
use crate::error::{Error, Result};
use crate::geometry::{Geometry, LinkCollision};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

mod names;

/// Read and validate the URDF file at `path`.
pub fn load_chain(path: &Path) -> Result<Chain> {
    parse_chain(&read_text(path)?).map_err(|e| e.in_file(path))
}

/// The text of the URDF file at `path`, or an error naming it and the fix.
pub fn read_text(path: &Path) -> Result<String> {
    crate::error::read_input_text(path).map_err(|e| {
        Error::unreadable(
            path,
            "URDF file",
            &e,
            "pass an existing URDF file, e.g. --urdf robots/scara.urdf",
        )
    })
}

/// Whether byte `at` of the XML `text` is inside a comment `<!-- … -->`.
fn in_comment(text: &str, at: usize) -> bool {
    let before = &text[..at];
    match (before.rfind("<!--"), before.rfind("-->")) {
        (Some(open), Some(close)) => open > close,
        (open, _) => open.is_some(),
    }
}

/// `text` with every CR that no LF follows made an LF: XML's end-of-line
/// handling (XML 1.0 §2.11, a lone CR ends a line as CR LF does) for the
/// one case the line numbers in this module's errors, which count LFs,
/// would miss: classic Mac OS line ends. One byte for one, so every byte
/// offset stays; LF and CR LF files are returned as they are.
fn lone_cr_as_lf(text: &str) -> std::borrow::Cow<'_, str> {
    let bytes = text.as_bytes();
    let lone = |i: usize| bytes[i] == b'\r' && bytes.get(i + 1) != Some(&b'\n');
    if !(0..bytes.len()).any(lone) {
        return std::borrow::Cow::Borrowed(text);
    }
    let out: Vec<u8> = (0..bytes.len())
        .map(|i| if lone(i) { b'\n' } else { bytes[i] })
        .collect();
    std::borrow::Cow::Owned(String::from_utf8(out).expect("an ASCII byte replaced by another"))
}

/// Parse and validate URDF text.
pub fn parse_chain(text: &str) -> Result<Chain> {
    let text = &*lone_cr_as_lf(text);
    // The XML parser reads a xacro file's macros as unknown elements and
    // drops them: the robot would come out with some of its links, or none.
    // Outside comments: a URDF expanded by xacro may keep commented-out macros.
    let macro_at = text
        .match_indices("<xacro:")
        .map(|(at, _)| at)
        .find(|&at| !in_comment(text, at));
    if let Some(l) = macro_at.map(|at| text[..at].matches('\n').count()) {
        return Err(Error::new(
            format!("line {} (`{}`)", l + 1, text.lines().nth(l).unwrap_or("").trim()),
            "this is a xacro file, not URDF: its macros and properties must be expanded first",
            "expand it to plain URDF, e.g. `xacro arm.urdf.xacro > arm.urdf` (ROS's xacro, also `pip install xacro`), and pass the .urdf",
        ));
    }
    if let Some(bad) = content_after_robot(text) {
        return Err(bad);
    }
    // urdf-rs's serde parse skips names it has no field for, so a typo
    // (`lowr=`, `<orign>`, `<robotx>`) would load as the default.
    if let Some(bad) = names::unknown_name(text) {
        return Err(bad);
    }
    let robot = urdf_rs::read_from_string(text).map_err(|e| {
        let lines = text.lines().count();
        if text.trim().is_empty() {
            Error::new(
                "<robot>",
                "the file is empty",
                "give a URDF robot description, e.g. robots/scara.urdf",
            )
        } else if !text.contains("<robot") {
            // Not cut off: another kind of file (a scenario passed as --urdf).
            Error::new(
                "<robot>",
                "the file has no <robot> element: it is not a URDF robot description",
                "pass a URDF file (e.g. --urdf robots/scara.urdf); a scenario goes to --scenario",
            )
        } else if !text.contains("</robot>") {
            // The XML parser only says "No elements found" for a cut-off file.
            Error::new(
                format!("line {lines} (the last)"),
                format!(
                    "the file ends before <robot> is closed: it looks truncated (the XML parser says: {e})"
                ),
                "restore the rest of the file, up to its closing </robot>",
            )
        } else if let Some(bad) = bad_attribute(text) {
            // The XML parser's message names no element; this one does.
            bad
        } else if let Some(bad) = missing_or_duplicate(text, &e.to_string()) {
            bad
        } else {
            Error::new(
                "<robot>",
                format!("not valid URDF XML: {e}"),
                "fix the XML so it follows http://wiki.ros.org/urdf/XML (every <joint> needs type, <parent link>, <child link>)",
            )
        }
    })?;
    build_chain(&robot)
}

/// Anything but whitespace and comments after the first `</robot>`: the XML
/// reader stops at the closing tag and drops the rest without a word, so
/// two URDFs concatenated load as the first robot alone.
fn content_after_robot(text: &str) -> Option<Error> {
    let end = text.find("</robot>")? + "</robot>".len();
    let mut rest = &text[end..];
    let mut offset = end;
    loop {
        let trimmed = rest.trim_start();
        offset += rest.len() - trimmed.len();
        rest = trimmed;
        match rest
            .strip_prefix("<!--")
            .and_then(|r| r.find("-->").map(|i| (r, i)))
        {
            Some((r, i)) => {
                offset += 4 + i + 3;
                rest = &r[i + 3..];
            }
            None => break,
        }
    }
    if rest.is_empty() {
        return None;
    }
    let line = text[..offset].lines().count() + usize::from(text[..offset].ends_with('\n'));
    let shown: String = rest
        .lines()
        .next()
        .unwrap_or("")
        .trim()
        .chars()
        .take(60)
        .collect();
    Some(Error::new(
        format!("line {line} (`{shown}`)"),
        "there is more after the closing </robot>: a URDF file describes one robot, and the XML reader would drop the rest without a word",
        "remove what follows </robot> (two URDFs concatenated? pass one file)",
    ))
}

/// URDF attributes that hold numbers: (attribute, how many numbers, an
/// example). Each name holds the same count wherever it appears (`xyz` in
/// `<origin>` and `<axis>`, `radius` in `<sphere>` and `<cylinder>`).
const NUMERIC_ATTRIBUTES: [(&str, usize, &str); 18] = [
    ("xyz", 3, "0 0 0.1"),
    ("rpy", 3, "0 0 0"),
    ("size", 3, "0.1 0.1 0.1"),
    ("scale", 3, "1 1 1"),
    ("value", 1, "1.5"),
    ("ixx", 1, "0.01"),
    ("ixy", 1, "0"),
    ("ixz", 1, "0"),
    ("iyy", 1, "0.01"),
    ("iyz", 1, "0"),
    ("izz", 1, "0.01"),
    ("lower", 1, "-1.57"),
    ("upper", 1, "1.57"),
    ("effort", 1, "10"),
    ("velocity", 1, "3"),
    ("radius", 1, "0.05"),
    ("length", 1, "0.2"),
    ("damping", 1, "0.1"),
];

/// The joint types the URDF reader knows (URDF's six, and `spherical`).
const JOINT_TYPES: [&str; 7] = [
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

/// The first attribute of `text` that the URDF reader cannot take — a number
/// that does not parse, the wrong count of numbers, an unknown joint type —
/// as an error naming its line, element and attribute; None if every one
/// reads (the problem is elsewhere: the XML parser's message stands).
/// `friction` is checked in `<dynamics>` only, the one URDF element that
/// gives it a number. A light scan of tags, not an XML parser: it runs only
/// once the URDF reader has refused the file, to say where.
fn bad_attribute(text: &str) -> Option<Error> {
    for (line, tag) in tags(text) {
        if tag.starts_with(['/', '?', '!']) {
            continue;
        }
        let element = tag.split_whitespace().next().unwrap_or("").trim_end_matches('/');
        for (attr, value) in attributes(tag) {
            let at = || format!("line {line}: <{element} {attr}=\"{value}\">");
            let numeric = NUMERIC_ATTRIBUTES
                .iter()
                .find(|(a, ..)| *a == attr)
                .copied()
                .or((attr == "friction" && element == "dynamics").then_some(("friction", 1, "0.05")));
            if let Some((_, count, example)) = numeric {
                let example = if element == "axis" { "0 0 1" } else { example };
                let write = if count == 1 {
                    "write one number".to_string()
                } else {
                    format!("write {} separated by spaces", numbers(count))
                };
                let parts: Vec<&str> = value.split_whitespace().collect();
                if let Some(word) = parts.iter().find(|w| w.parse::<f64>().is_err()) {
                    return Some(Error::new(
                        at(),
                        format!("\"{word}\" is not a number"),
                        format!("{write}, e.g. {attr}=\"{example}\""),
                    ));
                }
                if parts.len() != count {
                    return Some(Error::new(
                        at(),
                        format!("{attr} needs {}, found {}", numbers(count), parts.len()),
                        format!("{write}, e.g. {attr}=\"{example}\""),
                    ));
                }
            }
            if element == "joint" && attr == "type" && !JOINT_TYPES.contains(&value) {
                return Some(Error::new(
                    at(),
                    format!("\"{value}\" is not a URDF joint type"),
                    format!(
                        "use one of {} (this testbed moves revolute, continuous and prismatic joints)",
                        JOINT_TYPES.join(", ")
                    ),
                ));
            }
        }
    }
    None
}

/// Attributes the URDF reader requires of an element.
const REQUIRED_ATTRIBUTES: [(&str, &[&str]); 6] = [
    ("limit", &["effort", "velocity"]),
    ("inertia", &["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]),
    ("mass", &["value"]),
    ("parent", &["link"]),
    ("child", &["link"]),
    ("joint", &["name", "type"]),
];

/// Child elements the URDF reader requires of an element.
const REQUIRED_CHILDREN: [(&str, &[&str]); 2] = [
    ("inertial", &["mass", "inertia"]),
    ("joint", &["parent", "child"]),
];

/// Where the URDF reader's "missing field `x`" or "duplicate field `x`"
/// (`message`) is: the first element that lacks the required attribute or
/// child `x`, or holds child `x` twice, as an error naming its line and
/// element; None when the scan finds none (the reader's message stands).
/// A light scan of tags, like [`bad_attribute`].
fn missing_or_duplicate(text: &str, message: &str) -> Option<Error> {
    let field = |kind: &str| {
        let (_, rest) = message.split_once(&format!("{kind} field `"))?;
        rest.split_once('`').map(|(f, _)| f.to_string())
    };
    let (missing, duplicate) = (field("missing"), field("duplicate"));
    if missing.is_none() && duplicate.is_none() {
        return None;
    }
    // Open elements: (name, line, names of the children seen).
    let mut open: Vec<(String, usize, Vec<String>)> = Vec::new();
    for (line, tag) in tags(text) {
        if tag.starts_with(['?', '!']) {
            continue;
        }
        let ended = |(name, line, children): (String, usize, Vec<String>)| -> Option<Error> {
            let required = REQUIRED_CHILDREN.iter().find(|(e, _)| *e == name);
            if let (Some(m), Some((_, needs))) = (&missing, required)
                && needs.contains(&m.as_str())
                && !children.contains(m)
            {
                return Some(Error::new(
                    format!("line {line}: <{name}>"),
                    format!("<{name}> has no <{m}>"),
                    format!(
                        "add the <{m}> the URDF spec requires in every <{name}> (http://wiki.ros.org/urdf/XML)"
                    ),
                ));
            }
            if let Some(d) = &duplicate
                && children.iter().filter(|c| *c == d).count() > 1
            {
                return Some(Error::new(
                    format!("line {line}: <{name}>"),
                    format!("<{name}> holds <{d}> twice"),
                    if d == "inertial" {
                        "keep one <inertial> in it: merge the two into one for the link's whole mass"
                            .to_string()
                    } else {
                        format!(
                            "keep one <{d}> in it: the reader would take one and drop the other without a word"
                        )
                    },
                ));
            }
            None
        };
        if let Some(name) = tag.strip_prefix('/') {
            let name = name.trim();
            while let Some(top) = open.pop() {
                let done = top.0 == name;
                if let Some(e) = ended(top) {
                    return Some(e);
                }
                if done {
                    break;
                }
            }
            continue;
        }
        let element = tag
            .split_whitespace()
            .next()
            .unwrap_or("")
            .trim_end_matches('/')
            .to_string();
        if let Some(parent) = open.last_mut() {
            parent.2.push(element.clone());
        }
        if let Some(m) = &missing {
            let names: Vec<&str> = attributes(tag).iter().map(|(a, _)| *a).collect();
            let required = REQUIRED_ATTRIBUTES.iter().find(|(e, _)| *e == element);
            if let Some((_, needs)) = required
                && needs.contains(&m.as_str())
                && !names.contains(&m.as_str())
            {
                return Some(Error::new(
                    format!("line {line}: <{element}>"),
                    format!("<{element}> has no {m}=\"…\" attribute"),
                    format!(
                        "add it: the URDF spec requires {} in <{element}>",
                        needs
                            .iter()
                            .map(|a| format!("{a}=\"…\""))
                            .collect::<Vec<_>>()
                            .join(" ")
                    ),
                ));
            }
        }
        if !tag.trim_end().ends_with('/') {
            open.push((element, line, Vec::new()));
        }
    }
    None
}

/// The tags of `text` in order, each as (its 1-based line, the text between
/// `<` and `>`), up to the first `<` that is never closed. A light scan, not
/// an XML parser (comments and CDATA are not special): for the messages of
/// a file the URDF reader has already refused.
fn tags(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let (mut rest, mut offset, mut line, mut counted) = (text, 0, 1, 0);
    std::iter::from_fn(move || {
        let open = rest.find('<')?;
        let after = &rest[open + 1..];
        let close = after.find('>')?;
        let start = offset + open;
        line += text[counted..start].matches('\n').count();
        counted = start;
        offset += open + 1 + close + 1;
        rest = &after[close + 1..];
        Some((line, &after[..close]))
    })
}

/// "1 number", "3 numbers".
fn numbers(count: usize) -> String {
    crate::error::count(count, "number")
}

/// The `name="value"` (or `name='value'`) attributes of one tag's text.
fn attributes(tag: &str) -> Vec<(&str, &str)> {
    let mut out = Vec::new();
    let mut rest = tag;
    while let Some(eq) = rest.find('=') {
        let name = rest[..eq].split_whitespace().last().unwrap_or("");
        let after = rest[eq + 1..].trim_start();
        let Some(quote) = after.chars().next().filter(|c| *c == '"' || *c == '\'') else {
            break;
        };
        let Some(end) = after[1..].find(quote) else {
            break;
        };
        out.push((name, &after[1..1 + end]));
        rest = &after[1 + end + 1..];
    }
    out
}

/// Largest joint or inertial origin offset accepted (m).
pub const MAX_OFFSET: f64 = 100.0;

/// Largest link mass accepted (kg): a million tonnes, far above any robot
/// link, far below the magnitudes (1e200 kg) whose mass matrix overflows.
pub const MAX_MASS: f64 = 1e9;

/// Smallest positive link mass accepted (kg): a nanogram, a million times
/// lighter than the lightest link of the 69 URDFs of Gepetto's
/// example-robot-data (1e-6 kg), far above the masses (1e-160 kg) whose
/// inverse mass matrix overflows the bound estimate.
pub const MIN_MASS: f64 = 1e-12;

/// Largest principal moment of inertia accepted for one link, about its
/// centre of mass (kg·m²): about [`MAX_MASS`] at 30 m from its centre
/// (1e9 · 30² ≈ 1e12), as far beyond any robot link.
pub const MAX_PRINCIPAL_INERTIA: f64 = 1e12;

fn pose(p: &urdf_rs::Pose, what: &str) -> Result<Isometry3<f64>> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    if ![x, y, z, r, pi, ya].iter().all(|v| v.is_finite()) {
        return Err(Error::new(
            format!("{what} <origin>"),
            "xyz/rpy contain a non-finite number",
            "write finite numbers in xyz and rpy",
        ));
    }
    // A finite but absurd offset (say 1e300 m) overflows the kinematics to
    // inf/NaN and the mass matrix with it; no arm is this large.
    let far = x.abs().max(y.abs()).max(z.abs());
    if far > MAX_OFFSET {
        return Err(Error::new(
            format!("{what} <origin>"),
            format!("xyz has a component of {far:.3e} m, more than {MAX_OFFSET} m from the parent frame"),
            "give the offset in metres (a robot's frames are within a few metres of each other)",
        ));
    }
    // URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    ))
}

/// Validate one link's `<inertial>` and express it in the link frame.
/// `Ok(None)` for a massless frame (no `<inertial>`, or all zeros).
fn link_inertia(link: &urdf_rs::Link) -> Result<Option<Inertia>> {
    let what = format!("link \"{}\" <inertial>", link.name);
    let i = &link.inertial.inertia;
    let m = link.inertial.mass.value;
    let vals = [m, i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
    if !vals.iter().all(|v| v.is_finite()) {
        return Err(Error::new(
            what,
            "mass or inertia is not a finite number",
            "write finite numbers in <mass value> and <inertia>",
        ));
    }
    if vals.iter().all(|v| *v == 0.0) {
        return Ok(None);
    }
    if m <= 0.0 {
        return Err(Error::new(
            format!("{what} <mass value>"),
            format!("mass is {m}, but a link with inertia must have a positive mass"),
            "give the link's real mass in kg (> 0); remove <inertial> only from a massless frame fixed to a body with mass (a body a joint moves needs a mass)",
        ));
    }
    // An absurdly light link (1e-160 kg) overflows M⁻¹ in the bound
    // estimate, which then blamed the scenario's [bounds] and det J.
    if m < MIN_MASS {
        return Err(Error::new(
            format!("{what} <mass value>"),
            format!(
                "mass is {} kg, below the {} kg accepted: no robot link is that light, and such magnitudes overflow the inverse of the mass matrix",
                crate::report::number(m),
                crate::report::number(MIN_MASS)
            ),
            "give the link's mass in kg (a robot link weighs grams to tonnes); remove <inertial> only from a massless frame fixed to a body with mass (a body a joint moves needs a mass)",
        ));
    }
    // A finite but absurd mass (say 1e200 kg) overflows the dynamics: the
    // bound estimate then fails on NaN and blames the scenario's [bounds].
    if m > MAX_MASS {
        return Err(Error::new(
            format!("{what} <mass value>"),
            format!(
                "mass is {} kg, above the {} kg accepted: no robot link comes near it, and such magnitudes overflow the dynamics",
                crate::report::number(m),
                crate::report::number(MAX_MASS)
            ),
            "give the link's mass in kg (a robot link weighs grams to tonnes)",
        ));
    }
    let tensor = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    let eig = tensor.symmetric_eigen().eigenvalues;
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    // Likewise an absurd inertia. The eigen decomposition of 1e300-sized
    // terms can overflow to inf or NaN; the terms themselves (none exceeds
    // the largest principal moment of a rigid body's tensor) still show it.
    let largest = eig
        .iter()
        .chain(&[i.ixx, i.iyy, i.izz, i.ixy, i.ixz, i.iyz])
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    if largest > MAX_PRINCIPAL_INERTIA || !eig.iter().all(|v| v.is_finite()) {
        return Err(Error::new(
            format!("{what} <inertia>"),
            format!(
                "the inertia reaches {} kg·m², above the {} kg·m² accepted for a principal moment: no robot link comes near it, and such magnitudes overflow the dynamics",
                crate::report::number(largest),
                crate::report::number(MAX_PRINCIPAL_INERTIA)
            ),
            "give the inertia about the link's centre of mass in kg·m² (a robot link's is well below 1e4 kg·m²)",
        ));
    }
    let scale = a.abs().max(b.abs()).max(c.abs()).max(1e-300);
    let tol = 1e-12 * scale;
    // A zero principal moment is a point mass (all three) or a slender rod
    // (one): real URDFs give flange and payload links so. Such a link is
    // fine fixed to one with a real inertia; a moving body must still have
    // a positive definite one in all (checked once the links are merged).
    if a < -tol || b < -tol || c < -tol {
        return Err(Error::new(
            format!("{what} <inertia>"),
            format!(
                "the inertia tensor is not positive semi-definite (principal moments {a:.6e}, {b:.6e}, {c:.6e} kg·m²)"
            ),
            "use the inertia about the link's centre of mass: ixx, iyy, izz ≥ 0 and the off-diagonal terms small enough that no principal moment is negative",
        ));
    }
    if a > b + c + tol || b > a + c + tol || c > a + b + tol {
        return Err(Error::new(
            format!("{what} <inertia>"),
            format!(
                "principal moments {a:.6e}, {b:.6e}, {c:.6e} kg·m² break the triangle inequality (each must be ≤ the sum of the other two); no rigid body has this inertia"
            ),
            "recompute the inertia from the link's geometry (e.g. a solid box or cylinder formula)",
        ));
    }
    // Rotate the tensor from the inertial frame (origin rpy) into the link frame.
    let x = pose(&link.inertial.origin, &what)?;
    let local = Inertia {
        mass: m,
        com: Vector3::zeros(),
        inertia: tensor,
    };
    Ok(Some(local.transformed(&x)))
}

fn joint_kind(j: &urdf_rs::Joint) -> Result<Option<JointKind>> {
    use urdf_rs::JointType as T;
    // A mimic joint is not a degree of freedom of its own (q = k q_other + c):
    // taken as one, the model and both plants would simulate another robot.
    if let (Some(m), false) = (&j.mimic, j.joint_type == T::Fixed) {
        return Err(Error::new(
            format!("joint \"{}\" <mimic>", j.name),
            format!(
                "the joint mimics joint \"{}\": coupled joints are not supported (each moving joint is an independent degree of freedom here)",
                m.joint
            ),
            "in a copy of the URDF, make the joint type=\"fixed\" at the position you want, or remove <mimic> if it really moves on its own",
        ));
    }
    match j.joint_type {
        T::Fixed => Ok(None),
        T::Revolute | T::Continuous => Ok(Some(JointKind::Revolute)),
        T::Prismatic => Ok(Some(JointKind::Prismatic)),
        ref other => Err(Error::new(
            format!("joint \"{}\" type", j.name),
            format!(
                "type {other:?} is not supported: tsm-testbed simulates fixed-base serial arms with one-DoF joints"
            ),
            "use revolute, continuous, prismatic or fixed joints (a multi-DoF joint can be written as a series of one-DoF joints with small links between them: every link a joint moves needs a mass and an inertia > 0 here)",
        )),
    }
}

fn build_chain(robot: &urdf_rs::Robot) -> Result<Chain> {
    if robot.links.is_empty() {
        return Err(Error::new(
            "<robot>",
            "the robot has no <link>",
            "describe at least a base link and one moving link",
        ));
    }
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (k, l) in robot.links.iter().enumerate() {
        if link_index.insert(l.name.as_str(), k).is_some() {
            return Err(Error::new(
                format!("link \"{}\"", l.name),
                "two links have this name",
                "give every <link> a unique name",
            ));
        }
    }
    let mut joint_names: HashMap<&str, usize> = HashMap::new();
    for j in &robot.joints {
        if joint_names.insert(j.name.as_str(), 0).is_some() {
            return Err(Error::new(
                format!("joint \"{}\"", j.name),
                "two joints have this name",
                "give every <joint> a unique name (reports, saturation and stop messages name joints)",
            ));
        }
    }
    // children[link] = joints whose parent is that link; parent_joint[link] = the joint whose child it is.
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    for (k, j) in robot.joints.iter().enumerate() {
        joint_kind(j)?;
        let find = |name: &str, role: &str| {
            link_index.get(name).copied().ok_or_else(|| {
                Error::new(
                    format!("joint \"{}\" <{role} link=\"{name}\">", j.name),
                    format!("there is no <link name=\"{name}\">"),
                    "add the missing link or correct the name",
                )
            })
        };
        let p = find(&j.parent.link, "parent")?;
        let c = find(&j.child.link, "child")?;
        if let Some(other) = parent_joint[c] {
            return Err(Error::new(
                format!("joint \"{}\" <child link=\"{}\">", j.name, j.child.link),
                format!(
                    "link \"{}\" is already the child of joint \"{}\": the links form a loop, not a tree",
                    j.child.link, robot.joints[other].name
                ),
                "give every link at most one parent joint (closed chains are not supported)",
            ));
        }
        parent_joint[c] = Some(k);
        children[p].push(k);
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&l| parent_joint[l].is_none())
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(Error::new(
                "<joint> tree",
                "every link has a parent joint: the joints form a loop",
                "remove the joint that closes the loop so that one base link has no parent",
            ));
        }
        many => {
            let names: Vec<&str> = many.iter().map(|&l| robot.links[l].name.as_str()).collect();
            return Err(Error::new(
                "<link> tree",
                format!(
                    "{} links have no parent joint ({}): the robot is not one connected tree",
                    names.len(),
                    names.join(", ")
                ),
                "connect every link but the base to the tree with a joint",
            ));
        }
    };
    // moving_below[l]: does the subtree below link `l` contain a moving
    // joint? Bottom-up over the links in breadth-first order from the root,
    // iteratively: a chain of 10⁵ fixed links must not overflow the stack.
    let mut order = vec![root];
    let mut k = 0;
    while k < order.len() {
        let l = order[k];
        order.extend(
            children[l]
                .iter()
                .map(|&j| link_index[robot.joints[j].child.link.as_str()]),
        );
        k += 1;
    }
    // Every link but the root has a parent joint, so a link the walk from
    // the root did not reach hangs off a loop of joints cut off from it.
    if order.len() < robot.links.len() {
        let mut reached = vec![false; robot.links.len()];
        for &l in &order {
            reached[l] = true;
        }
        let cut_off: Vec<&str> = (0..robot.links.len())
            .filter(|&l| !reached[l])
            .map(|l| robot.links[l].name.as_str())
            .collect();
        // The loop itself: up the parent joints from a cut-off link until a
        // link repeats.
        let mut seen = vec![false; robot.links.len()];
        let mut l = (0..robot.links.len())
            .find(|&l| !reached[l])
            .expect("one is cut off");
        while !seen[l] {
            seen[l] = true;
            l = link_index[robot.joints[parent_joint[l].expect("not the root")]
                .parent
                .link
                .as_str()];
        }
        let mut cycle = Vec::new();
        let start = l;
        loop {
            let j = &robot.joints[parent_joint[l].expect("not the root")];
            cycle.push(j.name.as_str());
            l = link_index[j.parent.link.as_str()];
            if l == start {
                break;
            }
        }
        cycle.reverse();
        return Err(Error::new(
            "<joint> tree",
            format!(
                "{} {} not connected to the base link \"{}\": the joints {} form a loop",
                crate::error::count(cut_off.len(), "link"),
                if cut_off.len() == 1 { "is" } else { "are" },
                robot.links[root].name,
                cycle.join(" → ")
            ),
            format!(
                "give the chain's first joint the base link \"{}\" as its <parent> (a mistyped parent name closes such a loop), and remove the joint that closes it; cut off: {}",
                robot.links[root].name,
                cut_off.join(", ")
            ),
        ));
    }
    let mut moving_below = vec![false; robot.links.len()];
    for &l in order.iter().rev() {
        moving_below[l] = children[l].iter().any(|&j| {
            let jt = &robot.joints[j];
            jt.joint_type != urdf_rs::JointType::Fixed || moving_below[link_index[jt.child.link.as_str()]]
        });
    }

    let mut chain = Chain {
        name: robot.name.clone(),
        base_name: robot.links[root].name.clone(),
        base_inertia: Inertia::zero(),
        links: Vec::new(),
        frames: Vec::new(),
    };
    // Walk from the root: `body` is the current chain body, `x` the pose of the
    // current URDF link in that body's frame.
    let mut stack: Vec<(usize, usize, Isometry3<f64>)> = vec![(root, 0, Isometry3::identity())];
    // The one link (and its pose) from which the next moving joint leaves, if any.
    let mut next: Option<usize> = None; // the moving joint that leaves the current body
    let mut pending_pose: HashMap<usize, Isometry3<f64>> = HashMap::new();
    loop {
        while let Some((l, body, x)) = stack.pop() {
            let link = &robot.links[l];
            chain.frames.push(LinkFrame {
                name: link.name.clone(),
                body,
                pose: x,
                leaf: children[l].is_empty(),
            });
            if let Some(inertia) = link_inertia(link)? {
                let merged = inertia.transformed(&x);
                let target = if body == 0 {
                    &mut chain.base_inertia
                } else {
                    &mut chain.links[body - 1].inertia
                };
                *target = target.combined(&merged);
            }
            let moving_children: Vec<usize> = children[l]
                .iter()
                .copied()
                .filter(|&j| {
                    let jt = &robot.joints[j];
                    jt.joint_type != urdf_rs::JointType::Fixed
                        || moving_below[link_index[jt.child.link.as_str()]]
                })
                .collect();
            for &j in &children[l] {
                let jt = &robot.joints[j];
                let origin = x * pose(&jt.origin, &format!("joint \"{}\"", jt.name))?;
                if jt.joint_type == urdf_rs::JointType::Fixed {
                    stack.push((link_index[jt.child.link.as_str()], body, origin));
                } else if next.is_some() || moving_children.len() > 1 {
                    return Err(branch_error(robot, l, &moving_children));
                } else {
                    next = Some(j);
                    pending_pose.insert(j, origin);
                }
            }
            if moving_children.len() > 1 {
                return Err(branch_error(robot, l, &moving_children));
            }
        }
        let Some(j) = next.take() else { break };
        let jt = &robot.joints[j];
        let kind = joint_kind(jt)?.expect("moving joint");
        let axis_v = Vector3::from(jt.axis.xyz.0);
        if !axis_v.iter().all(|v| v.is_finite()) || axis_v.amax() < 1e-9 {
            return Err(Error::new(
                format!("joint \"{}\" <axis xyz>", jt.name),
                format!("axis {:?} has no direction", jt.axis.xyz.0),
                "give a non-zero axis, e.g. <axis xyz=\"0 0 1\"/>",
            ));
        }
        // Scaled by its largest component before it is normalised: the norm
        // of (1e300, 1e300, 1e300) overflows to inf, and the "unit" axis to 0.
        let axis_v = axis_v / axis_v.amax();
        let (lower, upper) = if jt.joint_type == urdf_rs::JointType::Continuous {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (jt.limit.lower, jt.limit.upper)
        };
        // The URDF spec requires <limit lower upper effort velocity> on revolute
        // and prismatic joints; urdf-rs reads a missing one as all zeros, i.e.
        // a joint that cannot move (lower = upper), which no arm has either.
        if jt.joint_type != urdf_rs::JointType::Continuous && lower == upper {
            return Err(Error::new(
                format!("joint \"{}\" <limit>", jt.name),
                format!(
                    "lower = upper = {}: a {} joint needs <limit> with lower < upper to move (the URDF spec requires the limit; a missing <limit> reads as lower = upper = 0)",
                    crate::report::number(lower),
                    if jt.joint_type == urdf_rs::JointType::Prismatic {
                        "prismatic"
                    } else {
                        "revolute"
                    }
                ),
                "add e.g. <limit lower=\"-2.5\" upper=\"2.5\" effort=\"30\" velocity=\"3\"/> (rad or m, N·m or N), or make an unlimited rotation type=\"continuous\"",
            ));
        }
        if lower.is_nan() || upper.is_nan() {
            return Err(Error::new(
                format!("joint \"{}\" <limit>", jt.name),
                format!("lower = {lower}, upper = {upper}: NaN is not a joint limit"),
                "write numbers in lower and upper (rad for revolute, m for prismatic)",
            ));
        }
        if lower > upper {
            return Err(Error::new(
                format!("joint \"{}\" <limit>", jt.name),
                format!("lower = {lower} is above upper = {upper}"),
                "set lower ≤ upper (rad for revolute, m for prismatic)",
            ));
        }
        // A stroke reaching 1e300 m puts the tool there: the model's
        // kinematics and mass matrix overflow, like an origin that far.
        if kind == JointKind::Prismatic && lower.abs().max(upper.abs()) > MAX_OFFSET {
            return Err(Error::new(
                format!("joint \"{}\" <limit>", jt.name),
                format!("the prismatic stroke [{lower:.3e}, {upper:.3e}] m reaches more than {MAX_OFFSET} m"),
                "give the stroke's limits in metres",
            ));
        }
        let damping = jt.dynamics.as_ref().map(|d| d.damping).unwrap_or(0.0);
        if !damping.is_finite() || damping < 0.0 {
            return Err(Error::new(
                format!("joint \"{}\" <dynamics damping>", jt.name),
                format!("damping = {damping} is not a finite non-negative number"),
                "write a damping ≥ 0 (N·m·s/rad or N·s/m), or remove the attribute",
            ));
        }
        let friction = jt.dynamics.as_ref().map(|d| d.friction).unwrap_or(0.0);
        if !friction.is_finite() || friction < 0.0 {
            return Err(Error::new(
                format!("joint \"{}\" <dynamics friction>", jt.name),
                format!("friction = {friction} is not a finite non-negative number"),
                "write a dry friction ≥ 0 (N·m for a revolute joint, N for a prismatic one), or remove the attribute",
            ));
        }
        // 0 is what urdf-rs reads for a joint without <limit> (a continuous
        // joint) and what URDFs write for "not given": no limit, as +inf.
        // A negative or NaN limit is no limit anyone meant.
        let (effort, velocity) = (jt.limit.effort, jt.limit.velocity);
        for (attr, v, unit) in [
            ("effort", effort, "N·m or N"),
            ("velocity", velocity, "rad/s or m/s"),
        ] {
            if v.is_nan() || v < 0.0 {
                return Err(Error::new(
                    format!("joint \"{}\" <limit {attr}>", jt.name),
                    format!("{attr} = {v} is not a limit ≥ 0"),
                    format!("write the joint's {attr} limit in {unit} (0 = no limit)"),
                ));
            }
        }
        let origin_rotation = pending_pose[&j].rotation.to_rotation_matrix().into_inner();
        let axis = Unit::new_normalize(axis_v);
        chain.links.push(Link {
            name: jt.child.link.clone(),
            joint: Joint {
                name: jt.name.clone(),
                kind,
                origin: pending_pose[&j],
                origin_rotation,
                coordinate_axis: Joint::find_coordinate_axis(kind, &origin_rotation, &axis),
                axis,
                lower,
                upper,
                effort: (effort.is_finite() && effort > 0.0).then_some(effort),
                velocity: (velocity.is_finite() && velocity > 0.0).then_some(velocity),
                damping,
                friction,
                armature: 0.0,
            },
            inertia: Inertia::zero(),
        });
        stack.push((
            link_index[jt.child.link.as_str()],
            chain.links.len(),
            Isometry3::identity(),
        ));
    }
    if chain.links.is_empty() {
        return Err(Error::new(
            "<joint>",
            "the robot has no revolute, continuous or prismatic joint",
            "add at least one moving joint",
        ));
    }
    for (k, link) in chain.links.iter().enumerate() {
        if link.inertia.mass <= 0.0 {
            return Err(Error::new(
                format!("link \"{}\" <inertial>", link.name),
                format!(
                    "the body moved by joint \"{}\" has zero mass (neither it nor any link fixed to it has an <inertial> with a mass; an all-zero <inertial> counts as none)",
                    link.joint.name
                ),
                "give the link an <inertial> with its mass (kg) and inertia (kg·m²)",
            ));
        }
        let eig = link.inertia.inertia.symmetric_eigen().eigenvalues;
        let largest = eig.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if eig.iter().any(|&v| v <= 1e-12 * largest) || largest == 0.0 {
            let links: Vec<&str> = chain
                .frames
                .iter()
                .filter(|f| f.body == k + 1)
                .map(|f| f.name.as_str())
                .collect();
            return Err(Error::new(
                format!("link \"{}\" <inertial> <inertia>", link.name),
                format!(
                    "the body moved by joint \"{}\" (links {}) has principal moments {:.6e}, {:.6e}, {:.6e} kg·m² about its centre of mass: a point mass or a slender rod alone is not a rigid body either plant can move",
                    link.joint.name,
                    links.join(", "),
                    eig[0],
                    eig[1],
                    eig[2]
                ),
                "give one of its links the inertia of its real shape (e.g. a solid box or cylinder formula); point-mass and rod links may be fixed to it",
            ));
        }
    }
    Ok(chain)
}

fn branch_error(robot: &urdf_rs::Robot, l: usize, joints: &[usize]) -> Error {
    let names: Vec<&str> = joints.iter().map(|&j| robot.joints[j].name.as_str()).collect();
    Error::new(
        format!("link \"{}\"", robot.links[l].name),
        format!(
            "the tree branches here into several moving chains (joints {}); only serial arms are supported",
            names.join(", ")
        ),
        "keep one serial chain of moving joints (side branches may only contain fixed joints)",
    )
}

/// The URDF's `<collision>` elements on the chain's bodies, and warnings
/// (a mesh that cannot be read is skipped with a warning naming it). Mesh
/// files are STL (binary or ASCII), read as their convex hull, relative to
/// the URDF's directory (`package://` and `file://` prefixes stripped).
pub fn load_collisions(path: &Path, chain: &Chain) -> Result<(Vec<LinkCollision>, Vec<String>)> {
    let text = read_text(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    parse_collisions(&text, dir, &path.display().to_string(), chain).map_err(|e| e.in_file(path))
}

/// The file a URDF mesh `filename` names, for a URDF in `dir`. `file://`
/// paths are taken as they are, plain ones relative to `dir`. A
/// `package://PKG/REST` path is resolved as ROS resolves it without ROS:
/// REST inside the package directory PKG, found as `dir` itself or an
/// ancestor named PKG (a URDF in PKG/urdf/), a directory PKG beside one of
/// those (a workspace's src/), or PKG in a directory of $ROS_PACKAGE_PATH;
/// the first that holds the file. If none does, the first candidate, for
/// the warning.
pub fn mesh_path(dir: &Path, filename: &str) -> std::path::PathBuf {
    if let Some(path) = filename.strip_prefix("file://") {
        return dir.join(path);
    }
    let Some(rest) = filename.strip_prefix("package://") else {
        return dir.join(filename);
    };
    let (pkg, inner) = rest.split_once('/').unwrap_or((rest, ""));
    let mut candidates = Vec::new();
    for a in dir.ancestors() {
        if a.file_name().is_some_and(|n| n == pkg) {
            candidates.push(a.join(inner));
        }
        candidates.push(a.join(pkg).join(inner));
    }
    if let Some(paths) = std::env::var_os("ROS_PACKAGE_PATH") {
        candidates.extend(std::env::split_paths(&paths).map(|p| p.join(pkg).join(inner)));
    }
    candidates
        .iter()
        .find(|c| c.is_file())
        .cloned()
        .unwrap_or_else(|| dir.join(rest))
}

/// [`load_collisions`] of URDF text: mesh files relative to `dir`; `source`
/// names the description in warnings (a file name, or "URDF text").
pub fn parse_collisions(
    text: &str,
    dir: &Path,
    source: &str,
    chain: &Chain,
) -> Result<(Vec<LinkCollision>, Vec<String>)> {
    let text = &*lone_cr_as_lf(text);
    let robot = urdf_rs::read_from_string(text)
        .map_err(|e| Error::new("<robot>", format!("not valid URDF XML: {e}"), "fix the XML"))?;
    let mut out = Vec::new();
    let mut warnings = Vec::new();
    for link in &robot.links {
        let Some(frame) = chain.frames.iter().find(|f| f.name == link.name) else {
            continue;
        };
        for c in &link.collision {
            let what = format!("link \"{}\" <collision>", link.name);
            let x = pose(&c.origin, &what)?;
            let positive = |v: f64, name: &str| -> Result<f64> {
                if v.is_finite() && v > 0.0 {
                    Ok(v)
                } else {
                    Err(Error::new(
                        format!("{what} <geometry> {name}"),
                        format!("{} is not a positive length", crate::report::number(v)),
                        "give lengths > 0 in m",
                    ))
                }
            };
            use urdf_rs::Geometry as G;
            let geometry = match &c.geometry {
                G::Box { size } => {
                    let [a, b, cc] = size.0;
                    Geometry::Box {
                        size: [positive(a, "size")?, positive(b, "size")?, positive(cc, "size")?],
                    }
                }
                G::Cylinder { radius, length } => Geometry::Cylinder {
                    radius: positive(*radius, "radius")?,
                    length: positive(*length, "length")?,
                },
                G::Sphere { radius } => Geometry::Sphere {
                    radius: positive(*radius, "radius")?,
                },
                G::Capsule { .. } => {
                    warnings.push(format!(
                        "{source}: {what}: a capsule is not supported and is left out of the collision checks"
                    ));
                    continue;
                }
                G::Mesh { filename, scale } => {
                    let file = mesh_path(dir, filename);
                    let scale = scale.as_ref().map_or([1.0; 3], |s| s.0);
                    // A zero factor flattens the mesh and a non-finite one
                    // leaves no vertex: the URDF is wrong, whatever the file
                    // holds. A negative factor mirrors it (URDFs use that
                    // for the left and right of a symmetric robot).
                    if let Some(bad) = scale.iter().find(|f| !(f.is_finite() && **f != 0.0)) {
                        return Err(Error::new(
                            format!("{what} <geometry> <mesh scale>"),
                            format!(
                                "the factor {} of scale=\"{} {} {}\" is not a finite, nonzero number",
                                crate::report::number(*bad),
                                crate::report::number(scale[0]),
                                crate::report::number(scale[1]),
                                crate::report::number(scale[2])
                            ),
                            "give three finite, nonzero factors, e.g. scale=\"0.001 0.001 0.001\" for a mesh in mm (negative ones mirror it), or leave scale out for 1 1 1",
                        ));
                    }
                    match crate::geometry::read_stl(&file, scale) {
                        Ok(points) => Geometry::ConvexHull { points },
                        Err(why) => {
                            let hint = if filename.starts_with("package://") {
                                " (a package:// path is looked up in a directory of the package's name above the URDF, or in $ROS_PACKAGE_PATH: keep the URDF inside its package, e.g. PKG/urdf/, or set ROS_PACKAGE_PATH)"
                            } else {
                                ""
                            };
                            warnings.push(format!(
                                "{source}: {what}: mesh \"{filename}\" ({}) cannot be read ({why}); the link has no collision shape there{hint}",
                                file.display()
                            ));
                            continue;
                        }
                    }
                }
            };
            out.push(LinkCollision {
                link: link.name.clone(),
                body: frame.body,
                pose: frame.pose * x,
                geometry,
            });
        }
    }
    Ok((out, warnings))
}

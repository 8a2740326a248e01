//! The names the URDF specification (<http://wiki.ros.org/urdf/XML>) defines
//! for each element the loader reads, and a scan that refuses their typos.
//!
//! urdf-rs reads the file through serde, which skips an attribute or element
//! it has no field for: `<limit lowr="-2.6">` loads with lower = 0,
//! `<orign>` in a joint with a zero origin, and `<robotx>` as a robot. The
//! scan tokenizes the XML with quick-xml (urdf-rs's own dependency) and
//! checks every name inside `<robot>` against the spec. A name within two
//! edits of a spec name the element lacks is a typo, refused with the name
//! meant. Any other name is an extension, ignored as ROS's own reader
//! ignores it: real robots' URDFs carry many (`<material>` inside
//! `<collision>`, `<contact>`, `<self_filter>`, `command_effort=`,
//! `dont_collapse=`, `<link type=…>`, all in Gepetto's example-robot-data),
//! and so do `<robot>`'s `<gazebo>`, `<transmission>` and `<ros2_control>`.
//! Names with a namespace prefix (`xmlns:xacro`, `xacro:…`) are XML's.

use crate::error::{Error, suggestion};
use quick_xml::events::{BytesStart, Event};

/// What the spec lets one element hold.
struct ElementSpec {
    /// The element's tag name.
    name: &'static str,
    /// Its attributes.
    attributes: &'static [&'static str],
    /// Its child elements.
    children: &'static [&'static str],
}

const fn spec(
    name: &'static str,
    attributes: &'static [&'static str],
    children: &'static [&'static str],
) -> ElementSpec {
    ElementSpec {
        name,
        attributes,
        children,
    }
}

/// The URDF elements, by name: the same name holds the same things wherever
/// it appears (`<origin>` in a joint, an inertial, a visual or a collision).
/// `quat_xyzw` (URDF 1.1) and `<limit>`'s acceleration, deceleration and
/// jerk (URDF 1.2) are the spec's later additions that urdf-rs reads;
/// `<capsule>` is urdf-rs's, which the collision loader warns about.
const ELEMENTS: [ElementSpec; 26] = [
    spec("robot", &["name", "version"], &["link", "joint", "material"]),
    spec("link", &["name"], &["inertial", "visual", "collision"]),
    spec("inertial", &[], &["origin", "mass", "inertia"]),
    spec("origin", &["xyz", "rpy", "quat_xyzw"], &[]),
    spec("mass", &["value"], &[]),
    spec("inertia", &["ixx", "ixy", "ixz", "iyy", "iyz", "izz"], &[]),
    spec("visual", &["name"], &["origin", "geometry", "material"]),
    spec("collision", &["name"], &["origin", "geometry"]),
    spec("geometry", &[], &["box", "cylinder", "sphere", "mesh", "capsule"]),
    spec("box", &["size"], &[]),
    spec("cylinder", &["radius", "length"], &[]),
    spec("sphere", &["radius"], &[]),
    spec("capsule", &["radius", "length"], &[]),
    spec("mesh", &["filename", "scale"], &[]),
    spec("material", &["name"], &["color", "texture"]),
    spec("color", &["rgba"], &[]),
    spec("texture", &["filename"], &[]),
    spec(
        "joint",
        &["name", "type"],
        &[
            "origin",
            "parent",
            "child",
            "axis",
            "calibration",
            "dynamics",
            "limit",
            "mimic",
            "safety_controller",
        ],
    ),
    spec("parent", &["link"], &[]),
    spec("child", &["link"], &[]),
    spec("axis", &["xyz"], &[]),
    spec("calibration", &["rising", "falling"], &[]),
    spec("dynamics", &["damping", "friction"], &[]),
    spec(
        "limit",
        &[
            "lower",
            "upper",
            "effort",
            "velocity",
            "acceleration",
            "deceleration",
            "jerk",
        ],
        &[],
    ),
    spec("mimic", &["joint", "multiplier", "offset"], &[]),
    spec(
        "safety_controller",
        &["soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity"],
        &[],
    ),
];

fn element_spec(name: &str) -> Option<&'static ElementSpec> {
    ELEMENTS.iter().find(|e| e.name == name)
}

/// One open element during the scan.
enum Open {
    /// An element the spec defines: its spec, and how errors name it
    /// (`joint "elbow" <limit>`).
    Checked(&'static ElementSpec, String),
    /// Inside an extension (`<gazebo>`, a namespaced element): not checked.
    Skipped,
}

/// The first name in `text` that the URDF spec does not define where it
/// stands — the root element if it is not `<robot>`, an attribute or a
/// child element of an element the loader reads — as an error naming its
/// line, its element and owner, and the fix; None if every name is the
/// spec's. Malformed XML ends the scan with None: urdf-rs's refusal, and
/// the messages built on it, say what is wrong there.
pub(super) fn unknown_name(text: &str) -> Option<Error> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut open: Vec<Open> = Vec::new();
    let mut seen_root = false;
    // Does <robot version> declare URDF 1.1 or later, which reads quat_xyzw?
    let mut reads_quat = false;
    // The line of the byte at `counted`, advanced tag by tag: counting from
    // the start at every tag took seconds on a URDF of 20 000 links.
    let (mut line, mut counted) = (1, 0);
    loop {
        // Text is an event of its own, so before a tag the position is its `<`.
        let at = usize::try_from(reader.buffer_position()).unwrap_or(usize::MAX);
        let (tag, empty) = match reader.read_event() {
            Ok(Event::Start(tag)) => (tag, false),
            Ok(Event::Empty(tag)) => (tag, true),
            Ok(Event::End(_)) => {
                open.pop();
                continue;
            }
            Ok(Event::Eof) | Err(_) => return None,
            Ok(_) => continue,
        };
        if let Some(skipped) = text.get(counted..at) {
            line += skipped.matches('\n').count();
            counted = at;
        }
        let name = String::from_utf8_lossy(tag.name().as_ref()).into_owned();
        let entered = match open.last() {
            None if seen_root => return None, // a second root: urdf-rs refuses it
            None => {
                seen_root = true;
                reads_quat = attribute(&tag, "version").is_some_and(|v| declares_1_1(&v));
                root(&tag, &name, line)
            }
            Some(Open::Skipped) => Ok(Open::Skipped),
            Some(Open::Checked(parent, owner)) => child(parent, owner, &tag, &name, line, reads_quat),
        };
        let entered = match entered {
            Ok(entered) => entered,
            Err(e) => return Some(e),
        };
        if !empty {
            open.push(entered);
        }
    }
}

/// The root element `tag`, named `name`, entered; an error unless it is a
/// `<robot>` with the spec's attributes.
fn root(tag: &BytesStart, name: &str, line: usize) -> Result<Open, Error> {
    if name != "robot" {
        return Err(Error::new(
            format!("line {line}: <{name}>"),
            format!("the root element is <{name}>: a URDF robot description is one <robot> element"),
            match suggestion(name, &["robot"]) {
                Some(s) => format!("did you mean <{s}>? Write <robot name=\"…\"> … </robot>"),
                None => "pass a URDF file, whose root element is <robot name=\"…\">".to_string(),
            },
        ));
    }
    checked(tag, "robot", "<robot>".to_string(), line)
}

/// The element `tag`, named `name`, entered inside `parent` (called
/// `owner` in errors); an error if the spec does not put it there or it has
/// an attribute the spec does not define. `reads_quat`: whether the file
/// declares URDF 1.1 or later.
fn child(
    parent: &'static ElementSpec,
    owner: &str,
    tag: &BytesStart,
    name: &str,
    line: usize,
    reads_quat: bool,
) -> Result<Open, Error> {
    // A namespaced element is another vocabulary's (xacro's, an
    // extension's); the spec says nothing of what is inside it.
    if name.contains(':') {
        return Ok(Open::Skipped);
    }
    if !parent.children.contains(&name) {
        // A near miss of a spec element is a typo; anything else is an
        // extension, whose content the spec says nothing of.
        return match suggestion(name, parent.children) {
            Some(meant) => Err(unknown_child(parent, owner, name, meant, line)),
            None => Ok(Open::Skipped),
        };
    }
    let label = if parent.name == "robot" {
        match attribute(tag, "name") {
            Some(n) => format!("{name} \"{n}\""),
            None => format!("<{name}>"),
        }
    } else {
        format!("{owner} <{name}>")
    };
    // urdf-rs, like urdfdom, drops quat_xyzw in a URDF 1.0 file: the
    // rotation would load as none.
    if name == "origin" && !reads_quat && attribute(tag, "quat_xyzw").is_some() {
        return Err(Error::new(
            format!("line {line}: {label}"),
            "`quat_xyzw` is URDF 1.1's, but <robot> declares no version 1.1 or later: the URDF reader would ignore it and load no rotation",
            "declare it, <robot name=\"…\" version=\"1.1\">, or write the rotation as rpy=\"roll pitch yaw\"",
        ));
    }
    checked(tag, name, label, line)
}

/// `tag` (the element `name`, called `label` in errors) entered as checked,
/// or the error for its first attribute the spec does not define.
fn checked(tag: &BytesStart, name: &str, label: String, line: usize) -> Result<Open, Error> {
    let spec = element_spec(name).expect("a spec element");
    for attr in tag.attributes().with_checks(false).flatten() {
        let attr = String::from_utf8_lossy(attr.key.as_ref()).into_owned();
        // `xmlns` and prefixed names (`xmlns:xacro`, `xml:lang`) are XML's.
        if attr == "xmlns" || attr.contains(':') || spec.attributes.contains(&attr.as_str()) {
            continue;
        }
        // A near miss of an attribute the element lacks is a typo, whose
        // attribute would load as its default; any other is an extension.
        // Only names the element lacks can be meant: `xpy` beside `rpy`
        // is `xyz` (2 edits) mistyped, though it is 1 edit from `rpy`.
        let lacked: Vec<&'static str> = spec
            .attributes
            .iter()
            .copied()
            .filter(|m| attribute(tag, m).is_none())
            .collect();
        let Some(meant) = suggestion(&attr, &lacked) else {
            continue;
        };
        let problem = format!(
            "`{attr}` is not an attribute of <{name}> in the URDF spec (http://wiki.ros.org/urdf/XML), and <{name}> has no `{meant}`: the URDF reader would ignore `{attr}` and load the default for `{meant}`"
        );
        return Err(Error::new(
            format!("line {line}: {label}"),
            problem,
            format!(
                "did you mean `{meant}`? (<{name}> takes {})",
                spec.attributes.join(", ")
            ),
        ));
    }
    Ok(Open::Checked(spec, label))
}

/// The error for a child element `name` that `parent` (called `owner`)
/// does not hold in the spec, a near miss of its child `meant`.
fn unknown_child(parent: &ElementSpec, owner: &str, name: &str, meant: &str, line: usize) -> Error {
    let problem = format!(
        "<{name}> is not an element of <{}> in the URDF spec (http://wiki.ros.org/urdf/XML): the URDF reader would ignore it and load the default for <{meant}>",
        parent.name
    );
    let holds: Vec<String> = parent.children.iter().map(|c| format!("<{c}>")).collect();
    Error::new(
        format!("line {line}: {owner}"),
        problem,
        format!(
            "did you mean <{meant}>? (<{}> holds {})",
            parent.name,
            holds.join(", ")
        ),
    )
}

/// Whether a `<robot version>` value is URDF 1.1 or later, read as urdf-rs
/// reads it ("MAJOR.MINOR"; anything else is 1.0).
fn declares_1_1(version: &str) -> bool {
    let parsed = version
        .trim()
        .split_once('.')
        .and_then(|(major, minor)| Some((major.parse::<u32>().ok()?, minor.parse::<u32>().ok()?)));
    parsed.is_some_and(|v| v >= (1, 1))
}

/// The value of `tag`'s attribute `key`, if it has one.
fn attribute(tag: &BytesStart, key: &str) -> Option<String> {
    tag.attributes()
        .with_checks(false)
        .flatten()
        .find(|a| a.key.as_ref() == key.as_bytes())
        .map(|a| String::from_utf8_lossy(&a.value).into_owned())
}

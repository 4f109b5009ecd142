//! The `.msg` definitions of `schemas/`, embedded, and composed with their
//! dependencies the way ROS 2 writes `ros2msg` schemas into MCAP files.

/// Every message definition feel writes or depends on, by full type name.
const DEFINITIONS: [(&str, &str); 11] = [
    ("builtin_interfaces/msg/Time", include_str!("../../../schemas/builtin_interfaces/msg/Time.msg")),
    ("std_msgs/msg/Header", include_str!("../../../schemas/std_msgs/msg/Header.msg")),
    ("std_msgs/msg/String", include_str!("../../../schemas/std_msgs/msg/String.msg")),
    ("geometry_msgs/msg/Vector3", include_str!("../../../schemas/geometry_msgs/msg/Vector3.msg")),
    ("geometry_msgs/msg/Quaternion", include_str!("../../../schemas/geometry_msgs/msg/Quaternion.msg")),
    ("geometry_msgs/msg/Transform", include_str!("../../../schemas/geometry_msgs/msg/Transform.msg")),
    (
        "geometry_msgs/msg/TransformStamped",
        include_str!("../../../schemas/geometry_msgs/msg/TransformStamped.msg"),
    ),
    ("tf2_msgs/msg/TFMessage", include_str!("../../../schemas/tf2_msgs/msg/TFMessage.msg")),
    ("sensor_msgs/msg/JointState", include_str!("../../../schemas/sensor_msgs/msg/JointState.msg")),
    ("feel_msgs/msg/Contact", include_str!("../../../schemas/feel_msgs/msg/Contact.msg")),
    ("feel_msgs/msg/Decision", include_str!("../../../schemas/feel_msgs/msg/Decision.msg")),
];

/// The raw `.msg` text of a type, e.g. `sensor_msgs/msg/JointState`.
pub fn definition(type_name: &str) -> Option<&'static str> {
    DEFINITIONS.iter().find(|(name, _)| *name == type_name).map(|(_, text)| *text)
}

/// The field types of the `.msg` language that are not messages.
const PRIMITIVES: [&str; 17] = [
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
    "int64", "uint64", "string", "wstring", "time", "duration",
];

/// `pkg/Name` and `pkg/msg/Name` both name `pkg/msg/Name`; a bare `Name`
/// is a message of the referring definition's own package.
fn full_name(reference: &str, own_package: &str) -> String {
    match reference.split('/').collect::<Vec<_>>()[..] {
        [package, name] => format!("{package}/msg/{name}"),
        [name] => format!("{own_package}/msg/{name}"),
        _ => reference.to_owned(),
    }
}

/// The message field types a definition of `own_package` refers to, in
/// order of appearance.
fn referenced_types(text: &str, own_package: &str) -> Vec<String> {
    text.lines()
        .map(|line| line.split('#').next().unwrap_or("").trim())
        .filter(|line| !line.is_empty() && !line.contains('='))
        .filter_map(|line| line.split_whitespace().next())
        .map(|field_type| field_type.split(['[', '<']).next().unwrap_or(field_type))
        .filter(|field_type| !PRIMITIVES.contains(field_type))
        .map(|field_type| full_name(field_type, own_package))
        .collect()
}

/// The package of a full type name: `geometry_msgs` of `geometry_msgs/msg/Vector3`.
fn package_of(type_name: &str) -> &str {
    type_name.split('/').next().unwrap_or(type_name)
}

/// The `ros2msg` schema of a type: its definition, then each dependency
/// (depth first, each once) after a line of 80 `=` and `MSG: pkg/Name`.
pub fn ros2msg_schema(type_name: &str) -> Option<String> {
    let mut text = definition(type_name)?.to_owned();
    let mut seen = vec![type_name.to_owned()];
    let mut pending = referenced_types(&text, package_of(type_name));
    pending.reverse();
    while let Some(dependency) = pending.pop() {
        if seen.contains(&dependency) {
            continue;
        }
        let body = definition(&dependency)?;
        let short = dependency.replace("/msg/", "/");
        if !text.ends_with('\n') {
            text.push('\n');
        }
        text.push_str(&"=".repeat(80));
        text.push_str(&format!("\nMSG: {short}\n{body}"));
        let mut nested = referenced_types(body, package_of(&dependency));
        nested.reverse();
        pending.extend(nested);
        seen.push(dependency);
    }
    Some(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_state_embeds_header_then_time() {
        let schema = ros2msg_schema("sensor_msgs/msg/JointState").unwrap();
        let header_at = schema.find("MSG: std_msgs/Header\n").unwrap();
        let time_at = schema.find("MSG: builtin_interfaces/Time\n").unwrap();
        assert!(header_at < time_at);
        assert_eq!(schema.matches(&"=".repeat(80)).count(), 2);
        assert!(schema.starts_with("# This is a message that holds data"));
    }

    #[test]
    fn contact_constants_are_not_dependencies() {
        let contact = definition("feel_msgs/msg/Contact").unwrap();
        assert_eq!(referenced_types(contact, "feel_msgs"), ["std_msgs/msg/Header"]);
    }

    #[test]
    fn same_package_references_resolve_to_their_package() {
        let schema = ros2msg_schema("tf2_msgs/msg/TFMessage").unwrap();
        let blocks: Vec<&str> = schema.lines().filter(|l| l.starts_with("MSG: ")).collect();
        assert_eq!(
            blocks,
            [
                "MSG: geometry_msgs/TransformStamped",
                "MSG: std_msgs/Header",
                "MSG: builtin_interfaces/Time",
                "MSG: geometry_msgs/Transform",
                "MSG: geometry_msgs/Vector3",
                "MSG: geometry_msgs/Quaternion",
            ]
        );
    }
}

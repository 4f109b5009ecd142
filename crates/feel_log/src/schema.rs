//! The `.msg` definitions of `schemas/`, embedded, and composed with their
//! dependencies the way ROS 2 writes `ros2msg` schemas into MCAP files.

/// Every message definition feel writes or depends on, by full type name.
const DEFINITIONS: [(&str, &str); 5] = [
    ("builtin_interfaces/msg/Time", include_str!("../../../schemas/builtin_interfaces/msg/Time.msg")),
    ("std_msgs/msg/Header", include_str!("../../../schemas/std_msgs/msg/Header.msg")),
    ("sensor_msgs/msg/JointState", include_str!("../../../schemas/sensor_msgs/msg/JointState.msg")),
    ("feel_msgs/msg/Contact", include_str!("../../../schemas/feel_msgs/msg/Contact.msg")),
    ("feel_msgs/msg/Decision", include_str!("../../../schemas/feel_msgs/msg/Decision.msg")),
];

/// The raw `.msg` text of a type, e.g. `sensor_msgs/msg/JointState`.
pub fn definition(type_name: &str) -> Option<&'static str> {
    DEFINITIONS.iter().find(|(name, _)| *name == type_name).map(|(_, text)| *text)
}

/// `pkg/Name` and `pkg/msg/Name` both name `pkg/msg/Name`.
fn full_name(reference: &str) -> String {
    match reference.split('/').collect::<Vec<_>>()[..] {
        [package, name] => format!("{package}/msg/{name}"),
        _ => reference.to_owned(),
    }
}

/// The complex field types a definition refers to, in order of appearance.
fn referenced_types(text: &str) -> Vec<String> {
    text.lines()
        .map(|line| line.split('#').next().unwrap_or("").trim())
        .filter(|line| !line.is_empty() && !line.contains('='))
        .filter_map(|line| line.split_whitespace().next())
        .map(|field_type| field_type.split(['[', '<']).next().unwrap_or(field_type))
        .filter(|field_type| field_type.contains('/'))
        .map(full_name)
        .collect()
}

/// The `ros2msg` schema of a type: its definition, then each dependency
/// (depth first, each once) after a line of 80 `=` and `MSG: pkg/Name`.
pub fn ros2msg_schema(type_name: &str) -> Option<String> {
    let mut text = definition(type_name)?.to_owned();
    let mut seen = vec![type_name.to_owned()];
    let mut pending = referenced_types(&text);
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
        let mut nested = referenced_types(body);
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
        assert_eq!(referenced_types(definition("feel_msgs/msg/Contact").unwrap()), ["std_msgs/msg/Header"]);
    }
}

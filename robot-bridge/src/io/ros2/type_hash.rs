//! REP 2016 type hashes (`RIHS01_<sha256>`) of the messages the bridge speaks, computed from
//! their `.msg` definitions (embedded from `robot-bridge/ros2/msg/`), as
//! `rosidl_generator_type_description` does: each type's fields become a type description
//! (name, field type id, capacities, nested type name), the type and every type it refers to
//! (sorted by name) are written as JSON with Python's `", "` and `": "` separators, and the
//! SHA-256 of that text is the hash. rmw_zenoh puts the hash in every data key and liveliness
//! token, so a wrong hash means a silent non-match with the robot.

use sha2::{Digest, Sha256};

/// A `.msg` definition: the full type name (`pkg/msg/Name`) and the file's text.
#[derive(Debug, Clone, Copy)]
pub struct MessageDefinition {
    /// `package/msg/Name`.
    pub type_name: &'static str,
    /// The `.msg` text.
    pub text: &'static str,
}

macro_rules! definition {
    ($package:literal, $name:literal) => {
        MessageDefinition {
            type_name: concat!($package, "/msg/", $name),
            text: include_str!(concat!(
                "../../../ros2/msg/",
                $package,
                "/msg/",
                $name,
                ".msg"
            )),
        }
    };
}

/// Every definition the bridge's messages need, themselves and what they refer to.
pub const DEFINITIONS: &[MessageDefinition] = &[
    definition!("builtin_interfaces", "Duration"),
    definition!("builtin_interfaces", "Time"),
    definition!("std_msgs", "Header"),
    definition!("std_msgs", "Float64MultiArray"),
    definition!("std_msgs", "MultiArrayLayout"),
    definition!("std_msgs", "MultiArrayDimension"),
    definition!("sensor_msgs", "JointState"),
    definition!("trajectory_msgs", "JointTrajectory"),
    definition!("trajectory_msgs", "JointTrajectoryPoint"),
];

/// `sensor_msgs/msg/JointState`.
pub const JOINT_STATE: &str = "sensor_msgs/msg/JointState";
/// `trajectory_msgs/msg/JointTrajectory`.
pub const JOINT_TRAJECTORY: &str = "trajectory_msgs/msg/JointTrajectory";
/// `std_msgs/msg/Float64MultiArray`.
pub const FLOAT64_MULTI_ARRAY: &str = "std_msgs/msg/Float64MultiArray";

/// A definition the hasher cannot read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{type_name}: {problem}")]
pub struct DefinitionError {
    /// The type whose definition failed.
    pub type_name: String,
    /// What is wrong.
    pub problem: String,
}

/// One field of a type description (`type_description_interfaces/msg/Field`).
#[derive(Debug, Clone, PartialEq, Eq)]
struct Field {
    name: String,
    type_id: u8,
    capacity: u64,
    string_capacity: u64,
    nested_type_name: String,
}

/// `type_description_interfaces/msg/FieldType` ids of the primitive types.
fn primitive_id(name: &str) -> Option<u8> {
    Some(match name {
        "int8" => 2,
        "uint8" | "char" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

/// Offsets of the field type id for arrays, bounded and unbounded sequences.
const ARRAY: u8 = 48;
const BOUNDED_SEQUENCE: u8 = 96;
const UNBOUNDED_SEQUENCE: u8 = 144;
const NESTED_TYPE: u8 = 1;

/// The fields of a `.msg` text (constants and comments dropped; a field's default value,
/// which the hash leaves out, ignored).
fn fields(definition: &MessageDefinition) -> Result<Vec<Field>, DefinitionError> {
    let package = definition.type_name.split('/').next().unwrap_or_default();
    let error = |problem: String| DefinitionError {
        type_name: definition.type_name.to_string(),
        problem,
    };
    let mut out = Vec::new();
    for (number, line) in definition.text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or_default().trim();
        if line.is_empty() {
            continue;
        }
        let mut tokens = line.split_whitespace();
        let (Some(kind), Some(name)) = (tokens.next(), tokens.next()) else {
            return Err(error(format!(
                "line {}: {line:?} is not a field",
                number + 1
            )));
        };
        if name.contains('=') || tokens.clone().next().is_some_and(|t| t.starts_with('=')) {
            continue; // a constant
        }
        let (base, suffix) = match kind.find('[') {
            Some(at) => (&kind[..at], Some(&kind[at..])),
            None => (kind, None),
        };
        if base.contains("<=") {
            return Err(error(format!(
                "line {}: bounded strings are not supported",
                number + 1
            )));
        }
        let (mut type_id, nested_type_name) = match primitive_id(base) {
            Some(id) => (id, String::new()),
            None => {
                let nested = match base.split('/').collect::<Vec<_>>()[..] {
                    [name] => format!("{package}/msg/{name}"),
                    [other, name] => format!("{other}/msg/{name}"),
                    _ => return Err(error(format!("line {}: type {base:?}", number + 1))),
                };
                (NESTED_TYPE, nested)
            }
        };
        let mut capacity = 0;
        match suffix {
            None => {}
            Some("[]") => type_id += UNBOUNDED_SEQUENCE,
            Some(bounds) => {
                let inner = bounds.trim_start_matches('[').trim_end_matches(']');
                let (offset, digits) = match inner.strip_prefix("<=") {
                    Some(digits) => (BOUNDED_SEQUENCE, digits),
                    None => (ARRAY, inner),
                };
                capacity = digits
                    .parse()
                    .map_err(|_| error(format!("line {}: array bound {bounds:?}", number + 1)))?;
                type_id += offset;
            }
        }
        out.push(Field {
            name: name.to_string(),
            type_id,
            capacity,
            string_capacity: 0,
            nested_type_name,
        });
    }
    if out.is_empty() {
        // rosidl gives an empty message one `uint8 structure_needs_at_least_one_member`.
        out.push(Field {
            name: "structure_needs_at_least_one_member".into(),
            type_id: 3,
            capacity: 0,
            string_capacity: 0,
            nested_type_name: String::new(),
        });
    }
    Ok(out)
}

fn definition_of(type_name: &str) -> Result<&'static MessageDefinition, DefinitionError> {
    DEFINITIONS
        .iter()
        .find(|d| d.type_name == type_name)
        .ok_or_else(|| DefinitionError {
            type_name: type_name.to_string(),
            problem: "no definition is embedded".into(),
        })
}

/// A JSON string as Python's `json.dumps(ensure_ascii=True)` writes it (the names here are
/// ASCII identifiers, so only `"` and `\` could need escaping).
fn json_string(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            c => {
                let mut units = [0u16; 2];
                for unit in c.encode_utf16(&mut units) {
                    out.push_str(&format!("\\u{unit:04x}"));
                }
            }
        }
    }
    out.push('"');
    out
}

fn type_description_json(type_name: &str, fields: &[Field]) -> String {
    let fields: Vec<String> = fields
        .iter()
        .map(|f| {
            format!(
                "{{\"name\": {}, \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": {}}}}}",
                json_string(&f.name),
                f.type_id,
                f.capacity,
                f.string_capacity,
                json_string(&f.nested_type_name)
            )
        })
        .collect();
    format!(
        "{{\"type_name\": {}, \"fields\": [{}]}}",
        json_string(type_name),
        fields.join(", ")
    )
}

/// The text that is hashed: the type's description and those of every type it refers to,
/// directly or not, sorted by name.
pub fn hashable_description(type_name: &str) -> Result<String, DefinitionError> {
    let own = fields(definition_of(type_name)?)?;
    let mut referenced = std::collections::BTreeMap::new();
    let mut queue: Vec<String> = own.iter().map(|f| f.nested_type_name.clone()).collect();
    while let Some(name) = queue.pop() {
        if name.is_empty() || referenced.contains_key(&name) {
            continue;
        }
        let nested = fields(definition_of(&name)?)?;
        queue.extend(nested.iter().map(|f| f.nested_type_name.clone()));
        referenced.insert(name, nested);
    }
    let referenced: Vec<String> = referenced
        .iter()
        .map(|(name, fields)| type_description_json(name, fields))
        .collect();
    Ok(format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        type_description_json(type_name, &own),
        referenced.join(", ")
    ))
}

/// The `RIHS01_<64 hex digits>` hash of `type_name`.
pub fn type_hash(type_name: &str) -> Result<String, DefinitionError> {
    let digest = Sha256::digest(hashable_description(type_name)?.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("RIHS01_{hex}"))
}

/// The DDS type name rmw_zenoh puts in keys: `pkg::msg::dds_::Name_`.
pub fn dds_type_name(type_name: &str) -> String {
    let mut parts = type_name.split('/');
    match (parts.next(), parts.next(), parts.next()) {
        (Some(package), Some(kind), Some(name)) => format!("{package}::{kind}::dds_::{name}_"),
        _ => type_name.replace('/', "::"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_embedded_definition_parses_and_hashes() {
        for definition in DEFINITIONS {
            let hash = type_hash(definition.type_name).unwrap();
            assert_eq!(hash.len(), 7 + 64, "{hash}");
        }
    }

    #[test]
    fn the_description_lists_fields_in_order_and_references_sorted() {
        let text = hashable_description(JOINT_STATE).unwrap();
        assert!(text.starts_with(
            "{\"type_description\": {\"type_name\": \"sensor_msgs/msg/JointState\", \"fields\": [{\"name\": \"header\", \"type\": {\"type_id\": 1, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"std_msgs/msg/Header\"}}, {\"name\": \"name\", \"type\": {\"type_id\": 161,"
        ), "{text}");
        let time = text
            .find("builtin_interfaces/msg/Time\", \"fields\"")
            .unwrap();
        let header = text.find("std_msgs/msg/Header\", \"fields\"").unwrap();
        assert!(time < header);
    }

    #[test]
    fn dds_names_follow_rmw_zenoh() {
        assert_eq!(
            dds_type_name(JOINT_TRAJECTORY),
            "trajectory_msgs::msg::dds_::JointTrajectory_"
        );
    }

    #[test]
    fn a_missing_definition_is_named() {
        let error = type_hash("geometry_msgs/msg/Pose").unwrap_err();
        assert!(error.to_string().contains("geometry_msgs/msg/Pose"));
    }
}

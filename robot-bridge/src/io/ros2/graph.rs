//! rmw_zenoh's conventions for a node and its publishers and subscribers: the data keys
//! `<domain>/<topic>/<dds type>/<type hash>`, the liveliness tokens under `@ros2_lv` that make
//! them visible to `ros2 node list` and `ros2 topic list`, the QoS text in those tokens, and
//! the attachment every published sample carries (sequence number, source timestamp,
//! publisher GID). Read from rmw_zenoh's `docs/design.md` and `liveliness_utils.cpp` (Jazzy
//! 0.2.4 and later: attachments in Zenoh's serializer layout, not the old string map).

use crate::io::ros2::type_hash::dds_type_name;

/// The admin space of rmw_zenoh's graph.
pub const ADMIN_SPACE: &str = "@ros2_lv";

/// A topic name in a liveliness token: `/` becomes `%`.
pub fn mangle(name: &str) -> String {
    if name.is_empty() || name == "/" {
        "%".into()
    } else {
        name.replace('/', "%")
    }
}

/// Checks a fully qualified ROS 2 topic name: `/` first, then words of letters, digits and
/// `_` separated by single `/` (no `~`, no substitutions, no trailing `/`).
pub fn check_topic(name: &str) -> Result<(), String> {
    let Some(rest) = name.strip_prefix('/') else {
        return Err(format!("topic {name:?} must start with '/'"));
    };
    if rest.is_empty() {
        return Err(format!("topic {name:?} has no name"));
    }
    for token in rest.split('/') {
        let valid = !token.is_empty()
            && !token.starts_with(|c: char| c.is_ascii_digit())
            && token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !valid {
            return Err(format!(
                "topic {name:?}: {token:?} is not a name (letters, digits and '_', not starting with a digit)"
            ));
        }
    }
    Ok(())
}

/// What kind of graph entity a token announces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    /// A publisher (`MP`).
    Publisher,
    /// A subscriber (`MS`).
    Subscriber,
}

impl EntityKind {
    /// The token's kind field.
    pub fn code(self) -> &'static str {
        match self {
            Self::Publisher => "MP",
            Self::Subscriber => "MS",
        }
    }
}

/// The default QoS of rclcpp publishers and subscribers (reliable, volatile, keep last 10,
/// no deadline, lifespan or liveliness lease), in the token's text form where a default field
/// is left empty.
pub const DEFAULT_QOS: &str = "::,10:,:,:,,";

/// A ROS 2 node on one Zenoh session.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Node {
    /// ROS domain id.
    pub domain_id: u32,
    /// The Zenoh session's id, as rmw_zenoh writes it (hex).
    pub zid: String,
    /// The node's id within the session.
    pub node_id: u32,
    /// Namespace, `/` for none.
    pub namespace: String,
    /// Node name.
    pub name: String,
}

impl Node {
    /// `@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/<enclave>/<namespace>/<name>`.
    pub fn token(&self) -> String {
        format!(
            "{ADMIN_SPACE}/{}/{}/{}/{}/NN/%/{}/{}",
            self.domain_id,
            self.zid,
            self.node_id,
            self.node_id,
            mangle(&self.namespace),
            self.name
        )
    }
}

/// A publisher or subscriber of a node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoint {
    /// Publisher or subscriber.
    pub kind: EntityKind,
    /// The entity's id within the session (distinct from the node's).
    pub entity_id: u32,
    /// Fully qualified topic name.
    pub topic: String,
    /// `pkg/msg/Name`.
    pub type_name: String,
    /// `RIHS01_…`.
    pub type_hash: String,
}

impl Endpoint {
    /// The data key: `<domain>/<topic without its leading '/'>/<dds type>/<hash>`.
    pub fn key(&self, node: &Node) -> String {
        format!(
            "{}/{}/{}/{}",
            node.domain_id,
            self.topic.trim_start_matches('/'),
            dds_type_name(&self.type_name),
            self.type_hash
        )
    }

    /// The liveliness token of this endpoint on `node`.
    pub fn token(&self, node: &Node) -> String {
        format!(
            "{ADMIN_SPACE}/{}/{}/{}/{}/{}/%/{}/{}/{}/{}/{}/{DEFAULT_QOS}",
            node.domain_id,
            node.zid,
            node.node_id,
            self.entity_id,
            self.kind.code(),
            mangle(&node.namespace),
            node.name,
            mangle(&self.topic),
            dds_type_name(&self.type_name),
            self.type_hash
        )
    }

    /// Every subscriber's token on this endpoint's topic and type, whatever its hash (a
    /// subscriber with another hash is found, and reported, rather than missed).
    pub fn subscribers_selector(&self, domain_id: u32) -> String {
        format!(
            "{ADMIN_SPACE}/{domain_id}/*/*/*/MS/*/*/*/{}/{}/*/*",
            mangle(&self.topic),
            dds_type_name(&self.type_name)
        )
    }

    /// The data key of this topic and type with any hash (for subscribing: a robot on a
    /// distribution whose hash differs, or that sends none, is still heard).
    pub fn any_hash_key(&self, domain_id: u32) -> String {
        format!(
            "{domain_id}/{}/{}/*",
            self.topic.trim_start_matches('/'),
            dds_type_name(&self.type_name)
        )
    }
}

/// The type hash field of a liveliness token (its third field from the end).
pub fn token_type_hash(token: &str) -> Option<&str> {
    let fields: Vec<&str> = token.split('/').collect();
    fields.len().checked_sub(2).map(|at| fields[at])
}

/// The 16-byte GID of an entity: the first half of SHA-256 over the session id and the
/// entity id, so that it is unique per session and stable within it.
pub fn gid(zid: &str, entity_id: u32) -> [u8; 16] {
    use sha2::{Digest, Sha256};
    let mut hasher = Sha256::new();
    hasher.update(zid.as_bytes());
    hasher.update(entity_id.to_le_bytes());
    let digest = hasher.finalize();
    let mut out = [0u8; 16];
    out.copy_from_slice(&digest[..16]);
    out
}

/// The attachment of a published sample: sequence number and source timestamp (ns since the
/// Unix epoch) as little-endian `i64`, then the GID as a byte array (its length as one LEB128
/// byte, 16, then the bytes), as Zenoh's serializer writes them.
pub fn attachment(sequence_number: i64, source_timestamp_ns: i64, gid: &[u8; 16]) -> Vec<u8> {
    let mut out = Vec::with_capacity(33);
    out.extend_from_slice(&sequence_number.to_le_bytes());
    out.extend_from_slice(&source_timestamp_ns.to_le_bytes());
    out.push(16);
    out.extend_from_slice(gid);
    out
}

/// Reads an attachment back: (sequence number, source timestamp, GID).
pub fn read_attachment(bytes: &[u8]) -> Option<(i64, i64, [u8; 16])> {
    if bytes.len() != 33 || bytes[16] != 16 {
        return None;
    }
    let i64_at = |at: usize| {
        let mut raw = [0u8; 8];
        raw.copy_from_slice(&bytes[at..at + 8]);
        i64::from_le_bytes(raw)
    };
    let mut gid = [0u8; 16];
    gid.copy_from_slice(&bytes[17..]);
    Some((i64_at(0), i64_at(8), gid))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node() -> Node {
        Node {
            domain_id: 0,
            zid: "a1b2".into(),
            node_id: 0,
            namespace: "/".into(),
            name: "quill_bridge".into(),
        }
    }

    fn publisher() -> Endpoint {
        Endpoint {
            kind: EntityKind::Publisher,
            entity_id: 1,
            topic: "/joint_trajectory_controller/joint_trajectory".into(),
            type_name: "trajectory_msgs/msg/JointTrajectory".into(),
            type_hash: "RIHS01_00".into(),
        }
    }

    #[test]
    fn keys_and_tokens_follow_rmw_zenoh() {
        let (node, publisher) = (node(), publisher());
        assert_eq!(
            publisher.key(&node),
            "0/joint_trajectory_controller/joint_trajectory/trajectory_msgs::msg::dds_::JointTrajectory_/RIHS01_00"
        );
        assert_eq!(node.token(), "@ros2_lv/0/a1b2/0/0/NN/%/%/quill_bridge");
        assert_eq!(
            publisher.token(&node),
            "@ros2_lv/0/a1b2/0/1/MP/%/%/quill_bridge/%joint_trajectory_controller%joint_trajectory/trajectory_msgs::msg::dds_::JointTrajectory_/RIHS01_00/::,10:,:,:,,"
        );
        assert_eq!(token_type_hash(&publisher.token(&node)), Some("RIHS01_00"));
        assert_eq!(
            publisher.subscribers_selector(3),
            "@ros2_lv/3/*/*/*/MS/*/*/*/%joint_trajectory_controller%joint_trajectory/trajectory_msgs::msg::dds_::JointTrajectory_/*/*"
        );
    }

    #[test]
    fn attachments_read_back() {
        let gid = gid("a1b2", 1);
        let bytes = attachment(7, 1_700_000_000_000_000_000, &gid);
        assert_eq!(bytes.len(), 33);
        assert_eq!(
            read_attachment(&bytes),
            Some((7, 1_700_000_000_000_000_000, gid))
        );
        assert_ne!(super::gid("a1b2", 2), gid);
    }

    #[test]
    fn topic_names_are_checked() {
        assert!(check_topic("/joint_states").is_ok());
        assert!(check_topic("/a/b_c/d1").is_ok());
        for bad in ["joint_states", "/", "/a//b", "/a/", "/1a", "/a b", "/a%b"] {
            assert!(check_topic(bad).is_err(), "{bad}");
        }
    }
}

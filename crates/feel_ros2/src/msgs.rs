//! The messages of the ROS 2 rig besides feel's own: ros2_control's
//! position commands.

use feel_log::cdr_read::{CdrError, CdrReader};
use serde::Serialize;

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
struct MultiArrayDimension {
    label: String,
    size: u32,
    stride: u32,
}

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
struct MultiArrayLayout {
    dim: Vec<MultiArrayDimension>,
    data_offset: u32,
}

/// `std_msgs/msg/Float64MultiArray`.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct Float64MultiArray {
    layout: MultiArrayLayout,
    data: Vec<f64>,
}

/// A position command as CDR: an empty layout and the values (what
/// `ros2 topic pub /forward_position_controller/commands` sends).
pub fn encode_command(values: &[f64]) -> Result<Vec<u8>, cdr::Error> {
    let message = Float64MultiArray {
        layout: MultiArrayLayout { dim: Vec::new(), data_offset: 0 },
        data: values.to_vec(),
    };
    cdr::serialize::<_, _, cdr::CdrLe>(&message, cdr::Infinite)
}

/// Why a command does not decode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CommandError {
    /// Its CDR does not decode.
    #[error(transparent)]
    Cdr(#[from] CdrError),
    /// Its layout's data offset is past its values.
    #[error("data offset {offset} beyond {values} values")]
    Offset {
        /// The layout's offset.
        offset: usize,
        /// Values the message has.
        values: usize,
    },
}

/// The values of a `std_msgs/msg/Float64MultiArray`, its layout checked.
pub fn decode_command(message: &[u8]) -> Result<Vec<f64>, CommandError> {
    let mut r = CdrReader::new(message)?;
    let dims = r.u32()?;
    for _ in 0..dims {
        r.str()?;
        r.u32()?;
        r.u32()?;
    }
    let offset = r.u32()? as usize;
    let data = r.f64_vec()?;
    data.get(offset..).map(<[f64]>::to_vec).ok_or(CommandError::Offset { offset, values: data.len() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_round_trip() {
        let bytes = encode_command(&[0.5, 1.0, -2.0, 1.25]).unwrap();
        assert_eq!(decode_command(&bytes).unwrap(), [0.5, 1.0, -2.0, 1.25]);
        assert!(matches!(decode_command(&bytes[..10]), Err(CommandError::Cdr(CdrError::Truncated { .. }))));
    }
}

//! The JSON subset of the Foxglove WebSocket protocol (`foxglove.websocket.v1`) that the live
//! server speaks: what it sends (serverInfo, status, advertise, binary message data and time)
//! and what it understands from a client (subscribe, unsubscribe, client advertise and
//! unadvertise, binary client message data). Everything else a client sends is answered with
//! an error status, never a dropped connection.

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// The subprotocols accepted, in order of preference. The Foxglove app offers both; the
/// `foxglove` crate's servers (and foxglove_bridge 3) answer only `foxglove.sdk.v1`, older
/// apps and Lichtblick only `foxglove.websocket.v1`. The two are the same protocol today.
pub const SUBPROTOCOLS: [&str; 2] = ["foxglove.websocket.v1", "foxglove.sdk.v1"];

/// Binary opcode, server → client: message data.
pub const OP_MESSAGE_DATA: u8 = 0x01;
/// Binary opcode, server → client: server time.
pub const OP_TIME: u8 = 0x02;
/// Binary opcode, client → server: client message data.
pub const OP_CLIENT_MESSAGE_DATA: u8 = 0x01;

/// `status` levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Informational.
    Info = 0,
    /// A warning.
    Warning = 1,
    /// An error (a refused command, a malformed frame).
    Error = 2,
}

/// A server channel as advertised.
#[derive(Debug, Clone, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Channel {
    /// Channel id (1-based, fixed for the server's life).
    pub id: u32,
    /// Topic name.
    pub topic: String,
    /// Message encoding: always `json`.
    pub encoding: String,
    /// Schema name (`foxglove.SceneUpdate`, …).
    pub schema_name: String,
    /// The JSON Schema, as a string.
    pub schema: String,
    /// Always `jsonschema`.
    pub schema_encoding: String,
}

/// `serverInfo`, sent first on every connection.
pub fn server_info(name: &str, session_id: &str) -> String {
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": ["clientPublish", "time"],
        "supportedEncodings": ["json"],
        "metadata": {},
        "sessionId": session_id,
    })
    .to_string()
}

/// `advertise` of every server channel.
pub fn advertise(channels: &[Channel]) -> String {
    json!({ "op": "advertise", "channels": channels }).to_string()
}

/// `status` with a message for the client to show.
pub fn status(level: Level, message: &str) -> String {
    json!({ "op": "status", "level": level as u8, "message": message }).to_string()
}

/// Binary message data: opcode, subscription id (u32 LE), log time (u64 LE, ns), payload.
pub fn message_data(subscription: u32, log_time: u64, payload: &[u8]) -> Vec<u8> {
    let mut frame = Vec::with_capacity(13 + payload.len());
    frame.push(OP_MESSAGE_DATA);
    frame.extend_from_slice(&subscription.to_le_bytes());
    frame.extend_from_slice(&log_time.to_le_bytes());
    frame.extend_from_slice(payload);
    frame
}

/// Binary server time: opcode, time (u64 LE, ns).
pub fn time(t: u64) -> Vec<u8> {
    let mut frame = Vec::with_capacity(9);
    frame.push(OP_TIME);
    frame.extend_from_slice(&t.to_le_bytes());
    frame
}

/// One subscription of a `subscribe`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Subscription {
    /// Chosen by the client.
    pub id: u32,
    /// A server channel id.
    pub channel_id: u32,
}

/// A channel a client advertises to publish on.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct ClientChannel {
    /// Chosen by the client.
    pub id: u32,
    /// Topic name.
    pub topic: String,
    /// Message encoding; only `json` is understood.
    pub encoding: String,
    /// Schema name (`geometry_msgs/Twist`, …); informational.
    #[serde(default)]
    pub schema_name: String,
}

/// What a client's text message asks for.
#[derive(Debug, Clone, PartialEq)]
pub enum ClientOp {
    /// Start streaming channels.
    Subscribe(Vec<Subscription>),
    /// Stop streaming subscriptions.
    Unsubscribe(Vec<u32>),
    /// Channels the client will publish on.
    Advertise(Vec<ClientChannel>),
    /// Client channels withdrawn.
    Unadvertise(Vec<u32>),
}

/// Why a client frame was not understood (answered with an error status).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Malformed(pub String);

impl std::fmt::Display for Malformed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

fn field<T: serde::de::DeserializeOwned>(v: &mut Value, op: &str, key: &str) -> Result<T, Malformed> {
    let raw = v.get_mut(key).map(Value::take).ok_or_else(|| Malformed(format!("{op}: missing `{key}`")))?;
    serde_json::from_value(raw).map_err(|e| Malformed(format!("{op}: bad `{key}`: {e}")))
}

/// Parses a client text message.
pub fn parse_text(text: &str) -> Result<ClientOp, Malformed> {
    let mut v: Value = serde_json::from_str(text).map_err(|e| Malformed(format!("not JSON: {e}")))?;
    let op = match v.get("op") {
        Some(Value::String(s)) => s.clone(),
        Some(_) => return Err(Malformed("`op` is not a string".into())),
        None => return Err(Malformed("no `op`".into())),
    };
    match op.as_str() {
        "subscribe" => Ok(ClientOp::Subscribe(field(&mut v, &op, "subscriptions")?)),
        "unsubscribe" => Ok(ClientOp::Unsubscribe(field(&mut v, &op, "subscriptionIds")?)),
        "advertise" => Ok(ClientOp::Advertise(field(&mut v, &op, "channels")?)),
        "unadvertise" => Ok(ClientOp::Unadvertise(field(&mut v, &op, "channelIds")?)),
        other => Err(Malformed(format!("unsupported op `{}`", truncate(other, 40)))),
    }
}

/// Splits a client binary message into channel id and payload.
pub fn parse_binary(frame: &[u8]) -> Result<(u32, &[u8]), Malformed> {
    match frame.split_first() {
        Some((&OP_CLIENT_MESSAGE_DATA, rest)) if rest.len() >= 4 => {
            let (id, payload) = rest.split_at(4);
            Ok((u32::from_le_bytes([id[0], id[1], id[2], id[3]]), payload))
        }
        Some((&OP_CLIENT_MESSAGE_DATA, _)) => Err(Malformed("client message data shorter than 5 bytes".into())),
        Some((op, _)) => Err(Malformed(format!("unsupported binary opcode 0x{op:02x}"))),
        None => Err(Malformed("empty binary frame".into())),
    }
}

/// At most `n` characters of `s`, for messages that quote client input.
pub fn truncate(s: &str, n: usize) -> String {
    match s.char_indices().nth(n) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_client_ops() {
        assert_eq!(
            parse_text(r#"{"op":"subscribe","subscriptions":[{"id":0,"channelId":3},{"id":7,"channelId":1}]}"#),
            Ok(ClientOp::Subscribe(vec![Subscription { id: 0, channel_id: 3 }, Subscription { id: 7, channel_id: 1 }]))
        );
        assert_eq!(parse_text(r#"{"op":"unsubscribe","subscriptionIds":[0]}"#), Ok(ClientOp::Unsubscribe(vec![0])));
        let adv = r#"{"op":"advertise","channels":[{"id":2,"topic":"/cmd_vel","encoding":"json","schemaName":"geometry_msgs/Twist"}]}"#;
        let Ok(ClientOp::Advertise(ch)) = parse_text(adv) else { panic!("advertise") };
        assert_eq!((ch[0].id, ch[0].topic.as_str(), ch[0].encoding.as_str()), (2, "/cmd_vel", "json"));
        assert_eq!(parse_text(r#"{"op":"unadvertise","channelIds":[2]}"#), Ok(ClientOp::Unadvertise(vec![2])));
    }

    #[test]
    fn garbage_is_malformed_not_a_panic() {
        for text in [
            "",
            "{",
            "[]",
            "null",
            r#"{"op":5}"#,
            r#"{"op":"subscribe"}"#,
            r#"{"op":"subscribe","subscriptions":[{"id":-1}]}"#,
            r#"{"op":"getParameters"}"#,
            "\u{0}\u{1}",
        ] {
            assert!(parse_text(text).is_err(), "{text:?}");
        }
        for frame in [&b""[..], &[0x01, 1, 2], &[0x02, 0, 0, 0, 0], &[0xff; 40]] {
            assert!(parse_binary(frame).is_err(), "{frame:?}");
        }
        assert_eq!(parse_binary(&[1, 5, 0, 0, 0, b'{', b'}']), Ok((5, &b"{}"[..])));
    }

    #[test]
    fn binary_frames_are_little_endian() {
        let f = message_data(0x0102_0304, 0x1122_3344_5566_7788, b"xy");
        assert_eq!(f, [1, 4, 3, 2, 1, 0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11, b'x', b'y']);
        assert_eq!(time(1), [2, 1, 0, 0, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn truncates_on_char_boundaries() {
        assert_eq!(truncate("ééé", 2), "éé…");
        assert_eq!(truncate("ab", 5), "ab");
    }
}

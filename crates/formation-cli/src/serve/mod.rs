//! `formation-cli serve`: the simulation in real time, streamed over the Foxglove WebSocket
//! protocol, with a bundled page, and driven by an operator's velocity commands.

mod command;
mod control;
mod http;
mod hub;
mod live;
mod protocol;
mod session;
mod topics;

pub use command::{ServeArgs, serve};

//! How the commands, benches and the console get their parts: the home
//! folder, the engine (model, manager, runner), the embedder, the senses
//! (ear, eye, faces) and the body (robot, voice). Nothing here imports
//! `cmd`, `bench` or `tui`.

pub mod body;
pub mod embed;
pub mod engine;
pub mod home;
pub mod senses;

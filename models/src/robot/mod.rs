//! Robot drivers behind the engine's `RobotDriver`: iCub over YARP and small
//! robots over a serial line. Both run as `Supervised` transports, so a lost
//! link is retried with backoff while the session goes on.

pub mod serial;
pub mod yarp;

//! The transports' tests (UDP, the embedded broker, mqtts through mosquitto): one test binary.

mod mqtt_embedded;
mod mqtts_mosquitto;
mod udp_loopback;

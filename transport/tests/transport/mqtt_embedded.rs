//! MqttLink through the embedded broker: topics, QoS 0 delivery, and the
//! errors for URLs that name no broker. (`mqtts://` is tested against
//! mosquitto in mqtts_mosquitto.rs: rumqttd here has no TLS listener.)

use std::net::{Ipv4Addr, SocketAddr};
use std::time::Duration;
use transport::{topics, EmbeddedBroker, MqttLink, MqttUrl, TransportError};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn publishes_reach_subscribers_through_the_embedded_broker() {
    let broker = EmbeddedBroker::start(SocketAddr::from((Ipv4Addr::LOCALHOST, 0))).unwrap();
    let url = MqttUrl::tcp(broker.addr());
    let mut car = MqttLink::connect(&url, "car", &[topics::virtual_filter("t")])
        .await
        .unwrap();
    let bridge = MqttLink::connect(&url, "bridge", &[]).await.unwrap();

    let id = [1, 2, 3, 4];
    // QoS 0 gives no guarantee; on loopback every message arrives in
    // practice, but send a few so one lost message cannot fail the test.
    for n in 0..5u8 {
        assert!(bridge.publish(topics::virtual_bsm("t", id), vec![n]));
    }
    let (topic, payload) = tokio::time::timeout(Duration::from_secs(5), car.recv())
        .await
        .expect("a message within 5 s")
        .expect("link open");
    assert_eq!(topic, "t/bsm/virtual/01020304");
    assert_eq!(topics::id_of(&topic), Some(id));
    assert!(payload[0] < 5);
    assert!(bridge.counters().published >= 1);
    assert!(car.counters().received >= 1);
    assert_eq!(car.counters().connects, 1);
}

#[tokio::test]
async fn embedded_names_no_broker_to_connect_to() {
    let embedded: MqttUrl = "embedded".parse().unwrap();
    assert!(matches!(
        MqttLink::connect(&embedded, "x", &[]).await,
        Err(TransportError::EmbeddedNeedsBroker)
    ));
}

#[tokio::test]
async fn no_broker_is_a_connect_error_not_a_hang() {
    // A port nobody listens on: bind and drop a listener to find one.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = MqttUrl::tcp(SocketAddr::from((Ipv4Addr::LOCALHOST, port)));
    let options = transport::MqttOptions {
        connect_timeout: Duration::from_secs(1),
        ..Default::default()
    };
    let err = MqttLink::connect_with(&url, "x", &[], options)
        .await
        .unwrap_err();
    assert!(matches!(err, TransportError::Connect { .. }), "{err}");
}

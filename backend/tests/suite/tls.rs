//! The console over TLS (`--tls-self-signed`, `--tls-cert`/`--tls-key`): a
//! client that trusts the rover's certificate gets the API, a plain HTTP
//! request to the TLS port gets nothing, and a peer that never finishes its
//! handshake is let go.

use crate::common::scratch;
use backend::live::Live;
use backend::{app, AppState};
use std::sync::Arc;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_rustls::rustls::pki_types::{CertificateDer, ServerName};
use tokio_rustls::rustls::{ClientConfig, RootCertStore};

/// Serves the console over TLS with a certificate made in a scratch folder;
/// returns the address and the certificate (for a client to trust).
async fn serve_tls(name: &str) -> (std::net::SocketAddr, CertificateDer<'static>) {
    let dir = scratch("tls", name);
    let tls = backend::tls::self_signed(&dir.join("tls"), &[]).expect("certificate made");
    let pem = std::fs::read(&tls.cert_path).expect("certificate file");
    let cert = rustls_pki_types::pem::PemObject::from_pem_slice(&pem).expect("one certificate");
    let (live, ends) = Live::idle();
    std::mem::forget(ends); // the idle mission stays open for the test's life
    let state = AppState::new(
        "tls-test-token-0123",
        live,
        dir.join("runs"),
        dir.join("maps"),
        None,
    )
    .with_tls(true);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let limits = backend::listen::Limits {
        header_timeout: std::time::Duration::from_millis(500),
        ..Default::default()
    };
    tokio::spawn(backend::listen::serve_tls(
        listener,
        app(state),
        limits,
        tls.acceptor,
        std::future::pending(),
    ));
    (addr, cert)
}

fn client(trusted: CertificateDer<'static>) -> tokio_rustls::TlsConnector {
    let mut roots = RootCertStore::empty();
    roots.add(trusted).expect("a usable root");
    #[allow(deprecated)] // ring, as the server (see backend/src/tls.rs)
    let provider = Arc::new(tokio_rustls::rustls::crypto::ring::default_provider());
    let config = ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .expect("protocols")
        .with_root_certificates(roots)
        .with_no_client_auth();
    tokio_rustls::TlsConnector::from(Arc::new(config))
}

#[tokio::test]
async fn a_client_that_trusts_the_certificate_gets_the_api() {
    let (addr, cert) = serve_tls("ok").await;
    let tcp = tokio::net::TcpStream::connect(addr).await.expect("connect");
    let name = ServerName::try_from("localhost").expect("name");
    let mut tls = client(cert).connect(name, tcp).await.expect("handshake");
    tls.write_all(b"GET /api/health HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")
        .await
        .expect("request");
    let mut answer = Vec::new();
    let _ = tls.read_to_end(&mut answer).await;
    let text = String::from_utf8_lossy(&answer);
    assert!(text.starts_with("HTTP/1.1 200"), "{text}");
}

#[tokio::test]
async fn a_plain_request_or_another_certificate_gets_nothing() {
    let (addr, _) = serve_tls("plain").await;
    let mut tcp = tokio::net::TcpStream::connect(addr).await.expect("connect");
    tcp.write_all(b"GET /api/health HTTP/1.1\r\nHost: localhost\r\n\r\n")
        .await
        .expect("request");
    let mut answer = Vec::new();
    let _ = tcp.read_to_end(&mut answer).await;
    assert!(
        !String::from_utf8_lossy(&answer).contains("HTTP/1.1 200"),
        "plain HTTP answered on the TLS port"
    );
    // A client that trusts only another rover's certificate refuses this one.
    let other = backend::tls::self_signed(&scratch("tls", "other").join("tls"), &[]).expect("made");
    let pem = std::fs::read(&other.cert_path).expect("file");
    let other_cert = rustls_pki_types::pem::PemObject::from_pem_slice(&pem).expect("cert");
    let tcp = tokio::net::TcpStream::connect(addr).await.expect("connect");
    let name = ServerName::try_from("localhost").expect("name");
    assert!(client(other_cert).connect(name, tcp).await.is_err());
}

#[tokio::test]
async fn a_peer_that_never_finishes_its_handshake_is_let_go() {
    let (addr, _) = serve_tls("silent").await;
    let mut tcp = tokio::net::TcpStream::connect(addr).await.expect("connect");
    // Says nothing: the server closes it after the header timeout (500 ms);
    // the read ends then, with no bytes. The outer bound only keeps a
    // broken server from hanging the suite.
    let mut buf = [0u8; 16];
    let read = tokio::time::timeout(std::time::Duration::from_secs(30), tcp.read(&mut buf))
        .await
        .expect("timed out waiting for the server to close the silent connection");
    assert!(matches!(read, Ok(0) | Err(_)), "{read:?}");
}

//! TLS for the console, so a phone on the rover's Wi-Fi sends the tokens
//! encrypted: a certificate and key the team brings (`--tls-cert`,
//! `--tls-key`, PEM files), or one this rover makes for itself on first use
//! and keeps (`--tls-self-signed`, in `<data-dir>/tls/`). A self-signed
//! certificate is trusted once by hand; its SHA-256 fingerprint is printed
//! so the operator can check it is this rover's before accepting it.

use rustls_pki_types::pem::PemObject;
use rustls_pki_types::{CertificateDer, PrivateKeyDer};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tokio_rustls::rustls::ServerConfig;
use tokio_rustls::TlsAcceptor;

/// Where a self-signed certificate and its key are kept.
pub const SELF_SIGNED_CERT: &str = "cert.pem";
pub const SELF_SIGNED_KEY: &str = "key.pem";

/// A server's TLS, ready to accept connections.
#[derive(Clone)]
pub struct Tls {
    pub acceptor: TlsAcceptor,
    /// SHA-256 of the certificate (DER), as colon-separated hex.
    pub fingerprint: String,
    /// The certificate file it came from.
    pub cert_path: PathBuf,
}

impl std::fmt::Debug for Tls {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tls")
            .field("cert_path", &self.cert_path)
            .field("fingerprint", &self.fingerprint)
            .finish_non_exhaustive()
    }
}

/// Loads a PEM certificate chain and its private key. Each error names
/// the flag, the file and what is wrong.
pub fn load(cert_path: &Path, key_path: &Path) -> Result<Tls, String> {
    let read = |flag: &str, path: &Path| {
        std::fs::read(path).map_err(|e| format!("{flag} {}: {e}", path.display()))
    };
    let cert_pem = read("--tls-cert", cert_path)?;
    let key_pem = read("--tls-key", key_path)?;
    let chain: Vec<CertificateDer<'static>> = CertificateDer::pem_slice_iter(&cert_pem)
        .collect::<Result<_, _>>()
        .map_err(|e| format!("--tls-cert {}: {e}", cert_path.display()))?;
    let Some(leaf) = chain.first() else {
        return Err(format!(
            "--tls-cert {}: no certificate in it (a PEM \"BEGIN CERTIFICATE\" block)",
            cert_path.display()
        ));
    };
    let fingerprint = fingerprint(leaf);
    let key = PrivateKeyDer::from_pem_slice(&key_pem).map_err(|e| {
        format!(
            "--tls-key {}: no private key in it ({e}); a PEM \"BEGIN PRIVATE KEY\" block is expected",
            key_path.display()
        )
    })?;
    // ring, not aws-lc-rs (rustls' post-quantum default): aws-lc-rs needs
    // cmake and builds differently per target, and the ARM rover build
    // takes no such dependency (scripts/test checks it). The key exchange
    // is X25519 and the P-curves, without the hybrid post-quantum group.
    #[allow(deprecated)]
    let provider = Arc::new(tokio_rustls::rustls::crypto::ring::default_provider());
    let config = ServerConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .map_err(|e| format!("TLS: {e}"))?
        .with_no_client_auth()
        .with_single_cert(chain, key)
        .map_err(|e| {
            format!(
                "--tls-key {}: does not fit the certificate in {} ({e})",
                key_path.display(),
                cert_path.display()
            )
        })?;
    Ok(Tls {
        acceptor: TlsAcceptor::from(Arc::new(config)),
        fingerprint,
        cert_path: cert_path.to_path_buf(),
    })
}

/// The rover's own certificate in `dir`, made on first use for `names`
/// (DNS names and IP addresses; localhost and 127.0.0.1 are always in it)
/// and kept, so a phone that trusted it once goes on trusting it.
pub fn self_signed(dir: &Path, names: &[String]) -> Result<Tls, String> {
    let cert_path = dir.join(SELF_SIGNED_CERT);
    let key_path = dir.join(SELF_SIGNED_KEY);
    if !cert_path.exists() || !key_path.exists() {
        let mut all: Vec<String> = vec!["localhost".into(), "127.0.0.1".into()];
        for n in names {
            if !n.is_empty() && !all.contains(n) {
                all.push(n.clone());
            }
        }
        let made = rcgen::generate_simple_self_signed(all)
            .map_err(|e| format!("--tls-self-signed: cannot make a certificate: {e}"))?;
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        write_private(&key_path, made.signing_key.serialize_pem().as_bytes())?;
        rover::atomic_write::write_atomic(&cert_path, made.cert.pem().as_bytes())
            .map_err(|e| format!("{}: {e}", cert_path.display()))?;
    }
    load(&cert_path, &key_path)
}

/// Writes a key readable by its owner only.
fn write_private(path: &Path, bytes: &[u8]) -> Result<(), String> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let tmp = path.with_extension("tmp");
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(&tmp)
        .map_err(|e| format!("{}: {e}", tmp.display()))?;
    f.write_all(bytes)
        .and_then(|()| f.sync_all())
        .map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// SHA-256 of a certificate, `AB:CD:…`, as browsers show it.
pub fn fingerprint(cert: &CertificateDer<'_>) -> String {
    let digest = ring::digest::digest(&ring::digest::SHA256, cert.as_ref());
    digest
        .as_ref()
        .iter()
        .map(|b| format!("{b:02X}"))
        .collect::<Vec<_>>()
        .join(":")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("comeback-tls-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_self_signed_certificate_is_made_once_and_kept() {
        let dir = scratch("kept");
        let first = self_signed(&dir, &["rover.local".into()]).expect("made");
        let again = self_signed(&dir, &[]).expect("loaded");
        assert_eq!(first.fingerprint, again.fingerprint, "the same certificate");
        assert_eq!(first.fingerprint.len(), 32 * 3 - 1);
        let mode = std::fs::metadata(dir.join(SELF_SIGNED_KEY))
            .unwrap()
            .permissions();
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(mode.mode() & 0o077, 0, "the key is the owner's alone");
    }

    #[test]
    fn bad_files_are_refused_naming_the_flag_and_the_file() {
        let dir = scratch("bad");
        let made = self_signed(&dir, &[]).expect("made");
        let cert = made.cert_path.clone();
        let key = dir.join(SELF_SIGNED_KEY);
        let missing = dir.join("nope.pem");
        let e = load(&missing, &key).unwrap_err();
        assert!(
            e.starts_with("--tls-cert ") && e.contains("nope.pem"),
            "{e}"
        );
        let e = load(&cert, &missing).unwrap_err();
        assert!(e.starts_with("--tls-key ") && e.contains("nope.pem"), "{e}");
        let empty = dir.join("empty.pem");
        std::fs::write(&empty, "not a certificate\n").unwrap();
        let e = load(&empty, &key).unwrap_err();
        assert!(e.contains("no certificate"), "{e}");
        let e = load(&cert, &empty).unwrap_err();
        assert!(e.contains("no private key"), "{e}");
        // Another rover's key does not fit this certificate.
        let other = scratch("other");
        self_signed(&other, &[]).expect("made");
        let e = load(&cert, &other.join(SELF_SIGNED_KEY)).unwrap_err();
        assert!(e.contains("does not fit"), "{e}");
    }
}

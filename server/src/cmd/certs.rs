//! `certs`: a throw-away certificate authority for a lab network, and the certificates and
//! passwords its server, agents and clients present (`--certs DIR` on every binary reads them).

use std::path::Path;

use anyhow::Context as _;
use pushoff_proto::net::certs as files;
use pushoff_proto::outln;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair, KeyUsagePurpose,
};

/// What `certs` was asked to make.
#[derive(Debug, clap::Args)]
pub(crate) struct CertsArgs {
    /// Output folder.
    #[arg(long)]
    pub(crate) out: std::path::PathBuf,
    /// The server's host names and addresses, comma-separated (those agents and clients
    /// connect to, e.g. tls/192.168.1.10:7447).
    #[arg(long, value_delimiter = ',', default_value = "localhost,127.0.0.1")]
    pub(crate) hosts: Vec<String>,
    /// Agent certificates to make.
    #[arg(long, default_value_t = 2)]
    pub(crate) agents: usize,
    /// Client certificates to make.
    #[arg(long, default_value_t = 1)]
    pub(crate) clients: usize,
}

/// Writes `text` to `path` (atomically), readable by its owner only when `secret`.
fn write(path: &Path, text: &str, secret: bool) -> anyhow::Result<()> {
    let write = if secret { pushoff_server::write_private } else { pushoff_server::write_atomic };
    Ok(write(path, text.as_bytes())?)
}

/// A random password: 24 characters of `a-z A-Z 0-9`.
fn password() -> anyhow::Result<String> {
    use ring::rand::SecureRandom as _;
    const ALPHABET: &[u8] = b"abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
    let mut bytes = [0u8; 24];
    ring::rand::SystemRandom::new().fill(&mut bytes).map_err(|_| anyhow::anyhow!("no random bytes from the system"))?;
    Ok(bytes.iter().map(|b| ALPHABET[usize::from(*b) % ALPHABET.len()] as char).collect())
}

/// A certificate of `name` (its common name) for `usage`, with `hosts` as subject alternative
/// names, signed by `issuer`; written as `DIR/{name}.pem` and `DIR/{name}-key.pem`.
fn issue(
    dir: &Path,
    name: &str,
    hosts: &[String],
    usage: ExtendedKeyUsagePurpose,
    issuer: &Issuer<'_, KeyPair>,
) -> anyhow::Result<()> {
    let key = KeyPair::generate()?;
    let mut params = CertificateParams::new(hosts.to_vec()).with_context(|| format!("--hosts {}", hosts.join(",")))?;
    params.distinguished_name.push(DnType::CommonName, name);
    params.extended_key_usages = vec![usage];
    params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
    let cert = params.signed_by(&key, issuer)?;
    write(&dir.join(files::cert_file(name)), &cert.pem(), false)?;
    write(&dir.join(files::key_file(name)), &key.serialize_pem(), true)
}

pub(crate) fn certs(args: &CertsArgs) -> anyhow::Result<()> {
    anyhow::ensure!(!args.hosts.is_empty(), "--hosts: give at least one host name or address of the server");
    for h in &args.hosts {
        let name = h.len() <= 253
            && !h.is_empty()
            && h.split('.').all(|l| {
                !l.is_empty()
                    && !l.starts_with('-')
                    && !l.ends_with('-')
                    && l.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-')
            });
        anyhow::ensure!(
            name || h.parse::<std::net::IpAddr>().is_ok(),
            "--hosts: {h:?} is neither an IP address nor a host name (letters, digits and '-' between dots)"
        );
    }
    anyhow::ensure!((1..=1000).contains(&args.agents), "--agents {}: expected 1 to 1000", args.agents);
    anyhow::ensure!((1..=1000).contains(&args.clients), "--clients {}: expected 1 to 1000", args.clients);
    std::fs::create_dir_all(&args.out).with_context(|| format!("{}", args.out.display()))?;
    let ca_key = KeyPair::generate()?;
    let mut ca = CertificateParams::new(Vec::<String>::new())?;
    ca.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca.distinguished_name.push(DnType::CommonName, "pushoff throw-away CA");
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign, KeyUsagePurpose::DigitalSignature];
    let ca_cert = ca.self_signed(&ca_key)?;
    write(&args.out.join(files::CA_FILE), &ca_cert.pem(), false)?;
    let issuer = Issuer::new(ca, ca_key);
    issue(&args.out, files::SERVER, &args.hosts, ExtendedKeyUsagePurpose::ServerAuth, &issuer)?;
    let mut names = Vec::new();
    for (role, n) in [(files::AGENT, args.agents), (files::CLIENT, args.clients)] {
        for k in 1..=n {
            let name = format!("{role}-{k}");
            issue(&args.out, &name, &[], ExtendedKeyUsagePurpose::ClientAuth, &issuer)?;
            names.push(name);
        }
    }
    let users = format!("{}:{}\n{}:{}\n", files::AGENT, password()?, files::CLIENT, password()?);
    write(&args.out.join(files::USERS_FILE), &users, true)?;
    outln!(
        "certs: {} (the CA's certificate; its key is not kept), {} for {}, {} and {} for agents and clients, {} (a password each for users {} and {})",
        args.out.join(files::CA_FILE).display(),
        files::cert_file(files::SERVER),
        args.hosts.join(", "),
        names.len(),
        files::key_file("NAME"),
        files::USERS_FILE,
        files::AGENT,
        files::CLIENT
    );
    Ok(())
}

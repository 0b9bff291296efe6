//! The secret of a lease: what proves that an outcome comes from the agent a trial was leased to.
//!
//! A lease reply gives each trial a `secret` (32 lowercase hex digits, 128 bits); the outcome of
//! the trial must carry it back. The server does not keep the secrets it handed out: a secret is
//! the first 16 bytes of HMAC-SHA256 under the server's [`LeaseKey`] (random, kept in the state
//! folder so a restarted server still knows the leases of its earlier starts) of the text
//! `pushoff-lease-v1\n{lease}\n{trial}\n{agent}` (the lease number in decimal, the trial id as
//! `robot/condition/step/generation/index`, the agent id). Nobody without the key can make the
//! secret of a lease, and a lease number (sequential, and in every reply) proves nothing.

use ring::hmac;

use crate::{ProtoError, TrialId};

/// Hex digits of a lease secret.
pub const LEASE_SECRET_HEX_CHARS: usize = 32;

/// Whether `text` is spelled as a lease secret: [`LEASE_SECRET_HEX_CHARS`] lowercase hex digits.
pub fn is_secret_text(text: &str) -> bool {
    text.len() == LEASE_SECRET_HEX_CHARS && text.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// The key a server makes lease secrets with.
#[derive(Clone)]
pub struct LeaseKey {
    bytes: [u8; 32],
    key: hmac::Key,
}

impl std::fmt::Debug for LeaseKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LeaseKey(..)")
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

impl LeaseKey {
    /// A key of these 32 bytes.
    pub fn from_bytes(bytes: [u8; 32]) -> LeaseKey {
        LeaseKey { bytes, key: hmac::Key::new(hmac::HMAC_SHA256, &bytes) }
    }

    /// A fresh key from the operating system's random source.
    pub fn random() -> Result<LeaseKey, ProtoError> {
        use ring::rand::SecureRandom as _;
        let mut bytes = [0u8; 32];
        ring::rand::SystemRandom::new().fill(&mut bytes).map_err(|_| ProtoError::Inconsistent {
            what: "lease key",
            field: "random source",
            why: "the operating system gave no random bytes",
        })?;
        Ok(LeaseKey::from_bytes(bytes))
    }

    /// The key as 64 hex digits (how a state folder keeps it).
    pub fn to_hex(&self) -> String {
        hex(&self.bytes)
    }

    /// A key written by [`LeaseKey::to_hex`].
    pub fn from_hex(text: &str) -> Result<LeaseKey, ProtoError> {
        let text = text.trim();
        let bad = ProtoError::Inconsistent { what: "lease key", field: "text", why: "is not 64 hex digits" };
        if text.len() != 64 || !text.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(bad);
        }
        let mut bytes = [0u8; 32];
        for (i, b) in bytes.iter_mut().enumerate() {
            *b = u8::from_str_radix(&text[2 * i..2 * i + 2], 16).map_err(|_| bad.clone())?;
        }
        Ok(LeaseKey::from_bytes(bytes))
    }

    /// The secret of lease `lease` of `trial` to `agent`.
    pub fn secret(&self, lease: u64, trial: &TrialId, agent: &str) -> String {
        let text = format!("pushoff-lease-v1\n{lease}\n{trial}\n{agent}");
        let tag = hmac::sign(&self.key, text.as_bytes());
        hex(&tag.as_ref()[..LEASE_SECRET_HEX_CHARS / 2])
    }

    /// A number in [0, 1) drawn from `label` under the key: the same for the same key and label,
    /// unknown to anyone without the key (which outcomes the server audits).
    pub fn draw(&self, label: &str) -> f64 {
        let tag = hmac::sign(&self.key, format!("pushoff-draw-v1\n{label}").as_bytes());
        let mut b = [0u8; 8];
        b.copy_from_slice(&tag.as_ref()[..8]);
        (u64::from_le_bytes(b) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Whether `secret` is the secret of lease `lease` of `trial` to `agent` (compared in time
    /// that does not depend on where it differs).
    pub fn verify(&self, secret: &str, lease: u64, trial: &TrialId, agent: &str) -> bool {
        let want = self.secret(lease, trial, agent);
        want.len() == secret.len() && want.bytes().zip(secret.bytes()).fold(0u8, |acc, (a, b)| acc | (a ^ b)) == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_secret_is_the_keyed_hash_of_lease_trial_and_agent() {
        let key = LeaseKey::from_bytes([7; 32]);
        let trial: TrialId = "pushbot/walking-0-45/run2/7/3".parse().unwrap();
        let s = key.secret(5, &trial, "lab-pc");
        assert_eq!(s.len(), LEASE_SECRET_HEX_CHARS);
        assert!(s.bytes().all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase()));
        assert!(is_secret_text(&s) && !is_secret_text(&s.to_uppercase()) && !is_secret_text(&s[1..]));
        assert!(key.verify(&s, 5, &trial, "lab-pc"));
        // Another lease number, agent, trial or key: another secret.
        assert!(!key.verify(&s, 6, &trial, "lab-pc"));
        assert!(!key.verify(&s, 5, &trial, "lab-pc2"));
        assert!(!key.verify(&s, 5, &"pushbot/walking-0-45/run2/7/4".parse().unwrap(), "lab-pc"));
        assert!(!LeaseKey::from_bytes([8; 32]).verify(&s, 5, &trial, "lab-pc"));
        assert!(!key.verify("", 5, &trial, "lab-pc"));
        assert!(!key.verify(&s[..31], 5, &trial, "lab-pc"));
        // Independent truth: HMAC-SHA256 of RFC 4231 test case 2 through the same primitive.
        let k = hmac::Key::new(hmac::HMAC_SHA256, b"Jefe");
        assert_eq!(
            hex(hmac::sign(&k, b"what do ya want for nothing?").as_ref()),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
        );
        // The key reads back from its text; a bad text is refused.
        assert_eq!(LeaseKey::from_hex(&key.to_hex()).unwrap().secret(5, &trial, "lab-pc"), s);
        assert!(LeaseKey::from_hex("00").is_err());
        assert!(LeaseKey::from_hex(&"zz".repeat(32)).is_err());
        // Draws: the same for the same label, in [0, 1), about uniform.
        assert_eq!(key.draw("x").to_bits(), key.draw("x").to_bits());
        let draws: Vec<f64> = (0..2000).map(|i| key.draw(&i.to_string())).collect();
        assert!(draws.iter().all(|d| (0.0..1.0).contains(d)));
        let below = draws.iter().filter(|d| **d < 0.25).count();
        assert!((400..600).contains(&below), "{below} of 2000 below 0.25");
        let a = LeaseKey::random().unwrap();
        let b = LeaseKey::random().unwrap();
        assert_ne!(a.to_hex(), b.to_hex());
    }
}

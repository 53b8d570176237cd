//! V2V broadcasts bound to their sender. Every session that sends broadcasts signs them with an
//! ed25519 key of its own (the signature is the sample's attachment). A controller's claim token
//! carries its verifying key; the bridge, which alone decides whose claim holds, hands every
//! receiver the verifying key of each vehicle's sender in the run status before step 0. A
//! receiver drops a broadcast that is unsigned or whose signature does not verify.

use ed25519_dalek::{Signature, Signer as _, SigningKey, VerifyingKey};

/// A session's signing key.
pub struct Signer(SigningKey);

impl Signer {
    /// A fresh key, from the operating system's randomness.
    pub fn new() -> Self {
        Self(SigningKey::from_bytes(&rand::random()))
    }

    /// The verifying key, hex (64 characters): what a claim token and the run status carry.
    pub fn public_hex(&self) -> String {
        hex::encode(self.0.verifying_key().as_bytes())
    }

    /// The signature of `message`, as a sample's attachment.
    pub fn sign(&self, message: &[u8]) -> zenoh::bytes::ZBytes {
        self.0.sign(message).to_bytes().to_vec().into()
    }
}

impl Default for Signer {
    fn default() -> Self {
        Self::new()
    }
}

/// A verifying key from its hex form; None when it is not one.
pub fn verifying_key(hex_key: &str) -> Option<VerifyingKey> {
    let bytes: [u8; 32] = hex::decode(hex_key).ok()?.try_into().ok()?;
    VerifyingKey::from_bytes(&bytes).ok()
}

/// Whether `signature` is `key`'s over `message` (strict: no malleable signatures).
pub fn verifies(key: &VerifyingKey, message: &[u8], signature: &[u8]) -> bool {
    let Ok(bytes) = <[u8; 64]>::try_from(signature) else {
        return false;
    };
    key.verify_strict(message, &Signature::from_bytes(&bytes))
        .is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_signature_verifies_under_its_key_only_and_only_for_its_message() {
        let (a, b) = (Signer::new(), Signer::new());
        let key_a = verifying_key(&a.public_hex()).unwrap();
        let sig = a.sign(b"step 7").to_bytes().to_vec();
        assert!(verifies(&key_a, b"step 7", &sig));
        assert!(!verifies(&key_a, b"step 8", &sig));
        let key_b = verifying_key(&b.public_hex()).unwrap();
        assert!(!verifies(&key_b, b"step 7", &sig));
        assert!(!verifies(&key_a, b"step 7", &sig[..63]));
        assert!(!verifies(&key_a, b"step 7", &[0; 64]));
        assert!(verifying_key("zz").is_none());
        assert!(verifying_key(&"ab".repeat(31)).is_none());
    }
}

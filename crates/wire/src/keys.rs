//! Signing identities: a publisher's Ed25519 key ([`PackKey`]), its public half as a trust-store
//! entry ([`PublicKeyEntry`]), the key id, and the key files.
//!
//! The **key id** is the first [`KEY_ID_BYTES`] bytes of the Ed25519 public key, as lower-case
//! hex. It only *names* a key: a receiver verifies with the full public key its trust store
//! holds under that id, so a sender that copies a trusted key id ("a stolen-looking key id")
//! without the matching secret key fails the signature check.
//!
//! A **private key file** (written by `infraloc keys new`, [`PackKey::save`]) is TOML, written
//! atomically with mode `0600`; [`PackKey::load`] refuses one that its group or others may read:
//!
//! ```toml
//! format = "infraloc-ed25519-secret-v1"
//! pack_id = "mssp-01"
//! key_id = "3d4017c3e843895a"
//! secret_key_hex = "<64 hex digits>"
//! ```

use std::fmt;
use std::io::Write;
use std::path::Path;

use ed25519_dalek::{Signature, Signer, SigningKey, VerifyingKey};
use serde::{Deserialize, Serialize};

use crate::error::WireError;
use crate::schema::check_id;

/// Bytes of the public key that make its id (16 hex digits). A lookup name, not a
/// fingerprint: verification always uses the full key.
pub const KEY_ID_BYTES: usize = 8;

/// The `format` line of a private key file.
pub const SECRET_KEY_FORMAT: &str = "infraloc-ed25519-secret-v1";

/// The key id of an Ed25519 public key: its first [`KEY_ID_BYTES`] bytes in lower-case hex.
pub fn key_id_of(public: &VerifyingKey) -> String {
    hex_encode(&public.as_bytes()[..KEY_ID_BYTES])
}

/// A publisher's signing identity: an Ed25519 secret key and the id of the pack (or vehicle)
/// it signs for. `Debug` never prints the secret; the secret is zeroed when dropped.
#[derive(Clone)]
pub struct PackKey {
    signing: SigningKey,
    pack_id: String,
}

impl fmt::Debug for PackKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PackKey")
            .field("pack_id", &self.pack_id)
            .field("key_id", &self.key_id())
            .finish_non_exhaustive()
    }
}

/// One trusted public key: what a trust store lists (`[[trusted]]` in `trust.toml`) and what
/// `infraloc keys new --public` writes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PublicKeyEntry {
    /// The key id ([`key_id_of`] the public key; checked when loaded).
    pub key_id: String,
    /// The 32-byte Ed25519 public key, 64 hex digits.
    pub public_key_hex: String,
    /// The publisher this key signs for: a pack's `pack_id` or a vehicle's `vehicle_id`.
    pub pack_id: String,
}

impl PublicKeyEntry {
    /// Checks the entry: a valid id, a valid (not weak) Ed25519 public key, and a key id that
    /// is the key's. Returns the verifying key. The error's location names the field.
    pub fn verifying_key(&self) -> Result<VerifyingKey, (&'static str, String)> {
        check_id("pack_id", &self.pack_id).map_err(|e| ("pack_id", e.to_string()))?;
        let bytes: [u8; 32] = hex_decode(&self.public_key_hex)
            .and_then(|b| b.try_into().map_err(|_| "must be 32 bytes (64 hex digits)".to_owned()))
            .map_err(|m| ("public_key_hex", m))?;
        let key = VerifyingKey::from_bytes(&bytes)
            .map_err(|e| ("public_key_hex", format!("not an Ed25519 public key: {e}")))?;
        if key.is_weak() {
            return Err(("public_key_hex", "a weak (small-order) Ed25519 key".to_owned()));
        }
        let id = key_id_of(&key);
        if id != self.key_id {
            return Err((
                "key_id",
                format!("{:?} is not this public key's id ({id})", self.key_id),
            ));
        }
        Ok(key)
    }

    /// The entry as a trust-store TOML fragment (one `[[trusted]]` table), ready to append to a
    /// `trust.toml`.
    pub fn to_toml(&self) -> String {
        format!(
            "[[trusted]]\nkey_id = \"{}\"\npublic_key_hex = \"{}\"\npack_id = \"{}\"\n",
            self.key_id, self.public_key_hex, self.pack_id
        )
    }
}

/// The private key file's fields.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SecretKeyFile {
    format: String,
    pack_id: String,
    key_id: String,
    secret_key_hex: String,
}

impl PackKey {
    /// A new key for `pack_id` from a cryptographically secure RNG (the binary passes
    /// [`rand_core::OsRng`]). Fails unless `pack_id` is a valid id.
    pub fn generate<R: rand_core::CryptoRng + rand_core::RngCore>(
        pack_id: impl Into<String>,
        rng: &mut R,
    ) -> Result<Self, WireError> {
        let pack_id = pack_id.into();
        check_id("pack_id", &pack_id)?;
        Ok(PackKey { signing: SigningKey::generate(rng), pack_id })
    }

    /// A new key for `pack_id` from the operating system's RNG.
    pub fn generate_os(pack_id: impl Into<String>) -> Result<Self, WireError> {
        Self::generate(pack_id, &mut rand_core::OsRng)
    }

    /// The key of a 32-byte secret seed: deterministic, for tests and examples (a seed that
    /// anyone can guess is no secret).
    ///
    /// ```
    /// use infraloc_wire::PackKey;
    /// let a = PackKey::from_seed("mssp-1", [7; 32]).unwrap();
    /// let b = PackKey::from_seed("mssp-1", [7; 32]).unwrap();
    /// assert_eq!(a.key_id(), b.key_id());
    /// assert_eq!(a.key_id().len(), 16);
    /// assert_eq!(a.public().pack_id, "mssp-1");
    /// ```
    pub fn from_seed(pack_id: impl Into<String>, seed: [u8; 32]) -> Result<Self, WireError> {
        let pack_id = pack_id.into();
        check_id("pack_id", &pack_id)?;
        Ok(PackKey { signing: SigningKey::from_bytes(&seed), pack_id })
    }

    /// The id of the pack (or vehicle) this key signs for.
    pub fn pack_id(&self) -> &str {
        &self.pack_id
    }

    /// The key id ([`key_id_of`] its public key).
    pub fn key_id(&self) -> String {
        key_id_of(&self.signing.verifying_key())
    }

    /// The public half, as a trust-store entry.
    pub fn public(&self) -> PublicKeyEntry {
        PublicKeyEntry {
            key_id: self.key_id(),
            public_key_hex: hex_encode(self.signing.verifying_key().as_bytes()),
            pack_id: self.pack_id.clone(),
        }
    }

    /// Signs `message`.
    pub(crate) fn sign(&self, message: &[u8]) -> Signature {
        self.signing.sign(message)
    }

    /// Writes the private key file atomically (temporary file + rename, `infraloc_io::atomic`)
    /// with mode `0600`.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), WireError> {
        let path = path.as_ref();
        let file = SecretKeyFile {
            format: SECRET_KEY_FORMAT.to_owned(),
            pack_id: self.pack_id.clone(),
            key_id: self.key_id(),
            secret_key_hex: hex_encode(self.signing.as_bytes()),
        };
        let body = toml::to_string(&file)
            .map_err(|e| WireError::file(path, "file", format!("cannot serialise: {e}")))?;
        let mut out = infraloc_io::atomic::AtomicFile::create(path)?;
        let text = format!(
            "# infraloc Ed25519 signing key of {:?}. SECRET: keep this file private (mode 0600);\n\
             # give receivers the public entry (`infraloc keys new --public`), never this file.\n{body}",
            self.pack_id
        );
        out.write_all(text.as_bytes())
            .map_err(|source| WireError::Io { path: path.to_path_buf(), source })?;
        out.commit_private()?;
        Ok(())
    }

    /// Reads a private key file. Refuses (an error naming the file and field) a file that its
    /// group or others may read (Unix), an unknown `format`, an unknown key, a malformed secret,
    /// or a `key_id` that is not the key's.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, WireError> {
        let path = path.as_ref();
        let io = |source| WireError::Io { path: path.to_path_buf(), source };
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(path).map_err(io)?.permissions().mode();
            if mode & 0o077 != 0 {
                return Err(WireError::file(
                    path,
                    "file",
                    format!(
                        "a private key readable by others (mode {:04o}); run `chmod 600` on it, or make a new key",
                        mode & 0o7777
                    ),
                ));
            }
        }
        let text = std::fs::read_to_string(path).map_err(io)?;
        let file: SecretKeyFile =
            toml::from_str(&text).map_err(|e| WireError::file(path, "file", e.to_string()))?;
        if file.format != SECRET_KEY_FORMAT {
            return Err(WireError::file(
                path,
                "format",
                format!("{:?}, expected {SECRET_KEY_FORMAT:?}", file.format),
            ));
        }
        check_id("pack_id", &file.pack_id)
            .map_err(|e| WireError::file(path, "pack_id", e.to_string()))?;
        let seed: [u8; 32] = hex_decode(&file.secret_key_hex)
            .and_then(|b| b.try_into().map_err(|_| "must be 32 bytes (64 hex digits)".to_owned()))
            .map_err(|m| WireError::file(path, "secret_key_hex", m))?;
        let key = PackKey { signing: SigningKey::from_bytes(&seed), pack_id: file.pack_id };
        if key.key_id() != file.key_id {
            return Err(WireError::file(
                path,
                "key_id",
                format!("{:?} is not this key's id ({})", file.key_id, key.key_id()),
            ));
        }
        Ok(key)
    }
}

/// Lower-case hex of `bytes`.
pub fn hex_encode(bytes: &[u8]) -> String {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        s.push(char::from(DIGITS[usize::from(b >> 4)]));
        s.push(char::from(DIGITS[usize::from(b & 0x0f)]));
    }
    s
}

/// The bytes of a hex string (either case); an error names the first bad digit.
pub fn hex_decode(s: &str) -> Result<Vec<u8>, String> {
    if s.len() % 2 != 0 {
        return Err(format!("{} hex digits: an odd number", s.len()));
    }
    let digit = |i: usize, c: u8| {
        (c as char)
            .to_digit(16)
            .map(|d| d as u8)
            .ok_or_else(|| format!("{:?} at position {i} is not a hex digit", c as char))
    };
    s.as_bytes()
        .chunks(2)
        .enumerate()
        .map(|(i, p)| Ok((digit(2 * i, p[0])? << 4) | digit(2 * i + 1, p[1])?))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_round_trips_and_rejects_garbage() {
        let b = [0u8, 1, 0x7f, 0x80, 0xff];
        assert_eq!(hex_encode(&b), "00017f80ff");
        assert_eq!(hex_decode("00017F80ff").unwrap(), b);
        assert!(hex_decode("0").is_err());
        assert!(hex_decode("zz").unwrap_err().contains("position 0"));
        assert!(hex_decode("é0").is_err());
    }

    #[test]
    fn save_writes_0600_and_load_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pack.key");
        let key = PackKey::from_seed("mssp-1", [3; 32]).unwrap();
        key.save(&path).unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o600);
        }
        let back = PackKey::load(&path).unwrap();
        assert_eq!(back.key_id(), key.key_id());
        assert_eq!(back.pack_id(), "mssp-1");
        assert_eq!(back.public(), key.public());
        assert!(!format!("{back:?}").contains(&hex_encode(key.signing.as_bytes())));
    }

    #[cfg(unix)]
    #[test]
    fn a_key_file_others_can_read_is_refused() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pack.key");
        PackKey::from_seed("mssp-1", [3; 32]).unwrap().save(&path).unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).unwrap();
        let err = PackKey::load(&path).unwrap_err().to_string();
        assert!(err.contains("chmod 600") && err.contains("pack.key"), "{err}");
    }

    #[test]
    fn a_tampered_key_file_is_refused_naming_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pack.key");
        PackKey::from_seed("mssp-1", [3; 32]).unwrap().save(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let other = PackKey::from_seed("mssp-1", [4; 32]).unwrap().key_id();
        let key_id_line = text.lines().find(|l| l.starts_with("key_id")).unwrap();
        let cases = [
            (text.replace(key_id_line, &format!("key_id = \"{other}\"")), "key_id"),
            (text.replace("secret_key_hex = \"", "secret_key_hex = \"zz"), "secret_key_hex"),
            (text.replace(SECRET_KEY_FORMAT, "v0"), "format"),
            (format!("{text}\nextra = 1\n"), "unknown field"),
        ];
        for (bad, expect) in cases {
            infraloc_io::atomic::write_atomic(&path, bad.as_bytes()).unwrap();
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
            }
            let err = PackKey::load(&path).unwrap_err().to_string();
            assert!(err.contains(expect), "{expect}: {err}");
        }
    }

    #[test]
    fn a_public_entry_with_a_wrong_key_id_or_key_is_refused() {
        let mut e = PackKey::from_seed("mssp-1", [5; 32]).unwrap().public();
        assert!(e.verifying_key().is_ok());
        e.key_id = "0000000000000000".into();
        assert_eq!(e.verifying_key().unwrap_err().0, "key_id");
        let mut e = PackKey::from_seed("mssp-1", [5; 32]).unwrap().public();
        e.public_key_hex.truncate(62);
        assert_eq!(e.verifying_key().unwrap_err().0, "public_key_hex");
        // The identity point (a small-order key) is refused.
        let mut e = PackKey::from_seed("mssp-1", [5; 32]).unwrap().public();
        e.public_key_hex = format!("01{}", "00".repeat(31));
        assert_eq!(e.verifying_key().unwrap_err().0, "public_key_hex");
    }
}

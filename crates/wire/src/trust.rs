//! The trust store: the public keys a receiver accepts messages from, by key id, each bound to
//! the one publisher id it may sign for. A TOML file (`examples/config/trust.toml` documents
//! it):
//!
//! ```toml
//! [[trusted]]
//! key_id = "3d4017c3e843895a"           # the key's id: first 8 bytes of the public key, hex
//! public_key_hex = "3d4017c3...(64 hex digits)"
//! pack_id = "mssp-01"                    # the pack (or vehicle) this key signs for
//! ```
//!
//! Loading refuses (naming the entry and field) an unknown key, a key id that is not its key's,
//! a malformed or weak public key, an invalid id, and a key id listed twice. A publisher may have
//! several keys (key rotation: list both while moving).

use std::collections::BTreeMap;
use std::path::Path;

use ed25519_dalek::VerifyingKey;
use serde::Deserialize;

use crate::error::WireError;
use crate::keys::PublicKeyEntry;

/// What the receiver holds of one trusted key.
#[derive(Debug, Clone)]
pub struct TrustedKey {
    /// The entry as listed.
    pub entry: PublicKeyEntry,
    /// The checked Ed25519 key.
    pub(crate) key: VerifyingKey,
}

/// Trusted public keys by key id.
#[derive(Debug, Clone, Default)]
pub struct TrustStore {
    keys: BTreeMap<String, TrustedKey>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TrustFile {
    #[serde(default)]
    trusted: Vec<PublicKeyEntry>,
}

const IN_MEMORY: &str = "<in-memory>";

impl TrustStore {
    /// An empty store (trusts nobody: every message is rejected as from an unknown key).
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a key. Fails if the entry is invalid or its key id is already in the store.
    ///
    /// ```
    /// use infraloc_wire::{PackKey, TrustStore};
    /// let key = PackKey::from_seed("mssp-1", [1; 32]).unwrap();
    /// let mut trust = TrustStore::new();
    /// trust.insert(key.public()).unwrap();
    /// assert!(trust.insert(key.public()).is_err()); // listed twice
    /// assert_eq!(trust.get(&key.key_id()).unwrap().entry.pack_id, "mssp-1");
    /// ```
    pub fn insert(&mut self, entry: PublicKeyEntry) -> Result<(), WireError> {
        self.insert_at(entry, Path::new(IN_MEMORY), "entry")
    }

    fn insert_at(
        &mut self,
        entry: PublicKeyEntry,
        path: &Path,
        location: &str,
    ) -> Result<(), WireError> {
        let key = entry
            .verifying_key()
            .map_err(|(field, m)| WireError::file(path, format!("{location}.{field}"), m))?;
        if self.keys.contains_key(&entry.key_id) {
            return Err(WireError::file(
                path,
                format!("{location}.key_id"),
                format!("key id {} is listed twice", entry.key_id),
            ));
        }
        self.keys.insert(entry.key_id.clone(), TrustedKey { entry, key });
        Ok(())
    }

    /// Parses a trust store's TOML text; `path` names it in errors.
    pub fn from_toml_str(text: &str, path: impl AsRef<Path>) -> Result<Self, WireError> {
        let path = path.as_ref();
        let file: TrustFile =
            toml::from_str(text).map_err(|e| WireError::file(path, "file", e.to_string()))?;
        let mut store = TrustStore::new();
        for (i, entry) in file.trusted.into_iter().enumerate() {
            store.insert_at(entry, path, &format!("trusted[{i}]"))?;
        }
        Ok(store)
    }

    /// Reads a trust store file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, WireError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| WireError::Io { path: path.to_path_buf(), source })?;
        Self::from_toml_str(&text, path)
    }

    /// The trusted key of a key id.
    pub fn get(&self, key_id: &str) -> Option<&TrustedKey> {
        self.keys.get(key_id)
    }

    /// How many keys are trusted.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// Whether no key is trusted.
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// The trusted entries, by key id.
    pub fn entries(&self) -> impl Iterator<Item = &PublicKeyEntry> {
        self.keys.values().map(|k| &k.entry)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PackKey;

    #[test]
    fn the_example_trust_store_loads() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/config/trust.toml");
        let store = TrustStore::load(path).unwrap();
        // The documented test seeds make exactly these keys.
        let seeds = [("mssp-01", 1), ("mssp-02", 2), ("mssp-03", 3), ("veh-1", 11), ("veh-2", 12)];
        assert_eq!(store.len(), seeds.len());
        for (id, seed) in seeds {
            let key = PackKey::from_seed(id, [seed; 32]).unwrap();
            assert_eq!(store.get(&key.key_id()).unwrap().entry, key.public());
        }
    }

    #[test]
    fn bad_entries_are_refused_naming_entry_and_field() {
        let a = PackKey::from_seed("mssp-1", [1; 32]).unwrap().public();
        let b = PackKey::from_seed("mssp-2", [2; 32]).unwrap().public();
        let ok = format!("{}\n{}", a.to_toml(), b.to_toml());
        assert_eq!(TrustStore::from_toml_str(&ok, "t.toml").unwrap().len(), 2);

        let twice = format!("{}\n{}", a.to_toml(), a.to_toml());
        let e = TrustStore::from_toml_str(&twice, "t.toml").unwrap_err().to_string();
        assert!(e.contains("trusted[1].key_id") && e.contains("twice"), "{e}");

        let wrong_id = ok.replacen(&a.key_id, &b.key_id, 1);
        let e = TrustStore::from_toml_str(&wrong_id, "t.toml").unwrap_err().to_string();
        assert!(e.contains("trusted[0].key_id"), "{e}");

        let bad_pack = ok.replacen("mssp-1", "mssp/1", 1);
        let e = TrustStore::from_toml_str(&bad_pack, "t.toml").unwrap_err().to_string();
        assert!(e.contains("trusted[0].pack_id"), "{e}");

        let unknown = format!("{}comment = \"x\"\n", a.to_toml());
        let e = TrustStore::from_toml_str(&unknown, "t.toml").unwrap_err().to_string();
        assert!(e.contains("t.toml") && e.contains("unknown field"), "{e}");
    }
}

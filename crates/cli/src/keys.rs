//! `infraloc keys`: signing keys for the live messages (`infraloc-wire`).
//!
//! - `infraloc keys new --pack-id ID --out PACK.key [--public PACK.pub.toml] [--force]`: a new
//!   Ed25519 key from the operating system's RNG, written atomically with mode 0600; its public
//!   entry (a `[[trusted]]` table for a receiver's `trust.toml`) to `--public` or stdout.
//! - `infraloc keys public PACK.key [--out PACK.pub.toml]`: the public entry of an existing key.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use infraloc_wire::PackKey;

/// The `keys` subcommands.
#[derive(Subcommand)]
pub enum KeysCommand {
    /// Make a new signing key for a pack (or vehicle): the private key file (mode 0600) and its
    /// public trust-store entry.
    New {
        /// The id of the pack or vehicle the key signs for (its `pack_id` / `vehicle_id`).
        #[arg(long)]
        pack_id: String,
        /// The private key file to write (refused if it exists, unless --force).
        #[arg(long)]
        out: PathBuf,
        /// Also write the public entry (a `[[trusted]]` table for trust.toml) here; default:
        /// print it.
        #[arg(long, value_name = "PACK.pub.toml")]
        public: Option<PathBuf>,
        /// Overwrite an existing key file (its old key is lost).
        #[arg(long)]
        force: bool,
    },
    /// Print (or write) the public trust-store entry of a private key file.
    Public {
        /// The private key file.
        key: PathBuf,
        /// Write the entry here instead of printing it.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// Runs a `keys` subcommand.
pub fn run(command: KeysCommand) -> Result<()> {
    match command {
        KeysCommand::New { pack_id, out, public, force } => {
            let entry = new_key(&pack_id, &out, public.as_deref(), force)?;
            eprintln!("wrote the private key {} (key id {})", out.display(), entry.key_id);
            match public {
                Some(p) => eprintln!("wrote its public entry {}", p.display()),
                None => print!("{}", entry.to_toml()),
            }
            Ok(())
        }
        KeysCommand::Public { key, out } => {
            let entry = PackKey::load(&key)?.public();
            match out {
                Some(p) => {
                    infraloc_io::atomic::refuse_output_over_input(&p, &[&key])?;
                    infraloc_io::atomic::write_atomic(&p, entry.to_toml().as_bytes())?;
                    eprintln!("wrote {}", p.display());
                }
                None => print!("{}", entry.to_toml()),
            }
            Ok(())
        }
    }
}

/// Makes a new key for `pack_id` from the OS RNG and writes it to `out` (mode 0600), and its
/// public entry to `public` if given. Refuses an existing `out` unless `force`, and a `public`
/// path that is `out`.
pub fn new_key(
    pack_id: &str,
    out: &Path,
    public: Option<&Path>,
    force: bool,
) -> Result<infraloc_wire::PublicKeyEntry> {
    if out.exists() && !force {
        bail!(
            "{} exists: refusing to overwrite a key (pass --force to replace it; the old key is lost)",
            out.display()
        );
    }
    if let Some(p) = public {
        if p == out {
            bail!("--public {} is the private key file --out", p.display());
        }
        infraloc_io::atomic::refuse_output_over_input(p, &[out])?;
    }
    let key = PackKey::generate_os(pack_id)?;
    key.save(out).with_context(|| format!("writing the key {}", out.display()))?;
    let entry = key.public();
    if let Some(p) = public {
        infraloc_io::atomic::write_atomic(p, entry.to_toml().as_bytes())?;
    }
    Ok(entry)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn new_writes_a_loadable_key_and_a_trust_entry_and_never_overwrites() {
        let dir = tempfile::tempdir().unwrap();
        let key = dir.path().join("pack.key");
        let public = dir.path().join("pack.pub.toml");
        let entry = new_key("mssp-1", &key, Some(&public), false).unwrap();
        let loaded = PackKey::load(&key).unwrap();
        assert_eq!(loaded.public(), entry);
        let store = infraloc_wire::TrustStore::load(&public).unwrap();
        assert_eq!(store.get(&entry.key_id).unwrap().entry, entry);

        let err = new_key("mssp-1", &key, None, false).unwrap_err().to_string();
        assert!(err.contains("refusing to overwrite"), "{err}");
        assert_eq!(PackKey::load(&key).unwrap().key_id(), entry.key_id);
        let again = new_key("mssp-1", &key, None, true).unwrap();
        assert_ne!(again.key_id, entry.key_id, "two OS-RNG keys alike");

        assert!(new_key("mssp-1", &dir.path().join("b.key"), Some(&public), false).is_ok());
        assert!(new_key("bad/id", &dir.path().join("c.key"), None, false).is_err());
        let same = dir.path().join("d.key");
        assert!(new_key("mssp-1", &same, Some(&same), false).is_err());
    }
}

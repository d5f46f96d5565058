//! Opening a Zenoh session the way every infraloc node does: peer mode, multicast scouting off,
//! listening only on the endpoints given, connecting only to the endpoints given.
//!
//! Endpoints are Zenoh locators `tcp/<ip>:<port>`. An unspecified address (`0.0.0.0`, `[::]`:
//! every interface) is refused: a node listens where it is told (loopback in tests and on one
//! machine, the road-side network's own interface in the field).

use std::net::SocketAddr;

use serde::{Deserialize, Serialize};

use crate::error::NodeError;

/// Where a node listens and whom it connects to (`[net]` of every node configuration).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetConfig {
    /// Endpoints to listen on, `tcp/<ip>:<port>` (e.g. `tcp/127.0.0.1:7447`); empty: none.
    pub listen: Vec<String>,
    /// Endpoints to connect to (another node's or a router's listener); empty: none.
    pub connect: Vec<String>,
}

impl NetConfig {
    /// Checks every endpoint: `tcp/<ip>:<port>`, a specific address (never `0.0.0.0` / `[::]`).
    pub fn validate(&self) -> Result<(), NodeError> {
        for e in self.listen.iter().chain(&self.connect) {
            check_endpoint(e)?;
        }
        if self.listen.is_empty() && self.connect.is_empty() {
            return Err(NodeError::Zenoh(
                "no endpoint: give a node at least one `listen` or `connect` endpoint (multicast \
                 scouting is off)"
                    .into(),
            ));
        }
        Ok(())
    }

    /// The Zenoh configuration: peer mode, multicast scouting off, these endpoints.
    pub fn zenoh_config(&self) -> Result<zenoh::Config, NodeError> {
        self.validate()?;
        let mut c = zenoh::Config::default();
        let list = |v: &[String]| {
            let items: Vec<String> = v.iter().map(|e| format!("{e:?}")).collect();
            format!("[{}]", items.join(","))
        };
        c.insert_json5("mode", "\"peer\"")?;
        c.insert_json5("scouting/multicast/enabled", "false")?;
        c.insert_json5("listen/endpoints", &list(&self.listen))?;
        c.insert_json5("connect/endpoints", &list(&self.connect))?;
        Ok(c)
    }

    /// Opens the session.
    pub async fn open(&self) -> Result<zenoh::Session, NodeError> {
        let c = self.zenoh_config()?;
        Ok(zenoh::open(c).await?)
    }
}

/// Checks one endpoint: `tcp/<ip>:<port>` with a specific (not unspecified) address.
pub fn check_endpoint(e: &str) -> Result<(), NodeError> {
    let bad = |why: &str| NodeError::Zenoh(format!("endpoint `{e}`: {why}"));
    let Some(addr) = e.strip_prefix("tcp/") else {
        return Err(bad("expected `tcp/<ip>:<port>` (only the TCP transport is built)"));
    };
    let addr: SocketAddr = addr.parse().map_err(|_| bad("expected `tcp/<ip>:<port>`"))?;
    if addr.ip().is_unspecified() {
        return Err(bad("an unspecified address listens on every interface; name one"));
    }
    if addr.port() == 0 {
        return Err(bad("port 0: name the port other nodes connect to"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked() {
        assert!(check_endpoint("tcp/127.0.0.1:7447").is_ok());
        assert!(check_endpoint("tcp/[::1]:7447").is_ok());
        for bad in ["udp/127.0.0.1:7447", "tcp/0.0.0.0:7447", "tcp/[::]:1", "tcp/localhost", "x"] {
            assert!(check_endpoint(bad).is_err(), "{bad}");
        }
        assert!(NetConfig::default().validate().is_err());
    }

    #[test]
    fn zenoh_config_is_built() {
        let n = NetConfig { listen: vec!["tcp/127.0.0.1:17447".into()], connect: vec![] };
        assert!(n.zenoh_config().is_ok());
    }
}

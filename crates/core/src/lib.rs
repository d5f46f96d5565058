#![deny(missing_docs)]
//! core

pub mod assoc;

//! CSV sign database reader.

use std::path::Path;

use super::{RawSign, SignRecord, locate, parse_facing_text, signs_error};
use crate::error::IoError;

/// Columns, in the documented order; the first seven are required.
const COLUMNS: &[&str] = &[
    "id",
    "lat_deg",
    "lon_deg",
    "height_m",
    "code_width_m",
    "code_height_m",
    "facing",
    "sign_type",
    "retroreflector",
];
const N_REQUIRED: usize = 7;

/// Parses CSV text with a header row into located records.
pub(crate) fn parse(path: &Path, text: &str) -> Result<Vec<(String, SignRecord)>, IoError> {
    // Spreadsheet programs like to start UTF-8 CSV files with a byte-order mark.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());

    let header_err = |m: String| signs_error(path, "line 1 (header)", m);
    let headers = reader.headers().map_err(|e| csv_error(path, &e))?.clone();
    if headers.is_empty() || headers.iter().all(str::is_empty) {
        return Err(header_err(format!(
            "missing header row; expected the columns {}",
            COLUMNS.join(",")
        )));
    }
    // column index for each of COLUMNS
    let mut index: [Option<usize>; COLUMNS.len()] = [None; COLUMNS.len()];
    for (i, name) in headers.iter().enumerate() {
        let key = name.to_ascii_lowercase();
        let Some(c) = COLUMNS.iter().position(|&col| col == key) else {
            return Err(header_err(format!(
                "unknown column {name:?} (allowed: {})",
                COLUMNS.join(", ")
            )));
        };
        if index[c].is_some() {
            return Err(header_err(format!("duplicate column {name:?}")));
        }
        index[c] = Some(i);
    }
    if let Some(c) = (0..N_REQUIRED).find(|&c| index[c].is_none()) {
        return Err(header_err(format!(
            "missing required column `{}` (required: {})",
            COLUMNS[c],
            COLUMNS[..N_REQUIRED].join(", ")
        )));
    }

    let mut out = Vec::new();
    for result in reader.records() {
        let row = result.map_err(|e| csv_error(path, &e))?;
        let line = row.position().map_or(0, |p| p.line());
        let base = format!("line {line}");
        let cell = |c: usize| -> Option<&str> {
            index[c].and_then(|i| row.get(i)).filter(|s| !s.is_empty())
        };
        let id = cell(0).map(str::to_owned);
        let location = locate(&base, id.as_deref());
        let raw = parse_row(&cell, id).map_err(|m| signs_error(path, &location, m))?;
        let record = raw.finish().map_err(|m| signs_error(path, &location, m))?;
        out.push((location, record));
    }
    Ok(out)
}

fn parse_row<'a>(
    cell: &impl Fn(usize) -> Option<&'a str>,
    id: Option<String>,
) -> Result<RawSign, String> {
    let number = |c: usize| -> Result<Option<f64>, String> {
        cell(c)
            .map(|s| {
                s.parse::<f64>()
                    .map_err(|_| format!("field `{}`: must be a number, got {s:?}", COLUMNS[c]))
            })
            .transpose()
    };
    let retroreflector = match cell(8) {
        None => None,
        Some(s) => Some(match s.to_ascii_lowercase().as_str() {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => {
                return Err(format!(
                    "field `retroreflector`: must be true, false, 1 or 0, got {s:?}"
                ));
            }
        }),
    };
    Ok(RawSign {
        id,
        lat_deg: number(1)?,
        lon_deg: number(2)?,
        height_m: number(3)?,
        code_width_m: number(4)?,
        code_height_m: number(5)?,
        facing: cell(6).map(parse_facing_text).transpose()?,
        sign_type: cell(7).map(str::to_owned),
        retroreflector,
    })
}

/// A csv crate error (bad UTF-8, wrong number of fields, …) as a located
/// sign database error.
fn csv_error(path: &Path, e: &csv::Error) -> IoError {
    let location = match e.position() {
        Some(p) => format!("line {}", p.line()),
        None => "file".to_owned(),
    };
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("expected {expected_len} fields like the header, found {len}")
        }
        csv::ErrorKind::Utf8 { .. } => "invalid UTF-8".to_owned(),
        _ => e.to_string(),
    };
    signs_error(path, &location, message)
}

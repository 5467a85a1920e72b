//! Skybrush's static-formation CSV (`Name,x_m,y_m,z_m,Red,Green,Blue`): one point per row,
//! the header (a first row whose first cell starts with `name`) and the colour columns
//! optional, names unique.
//!
//! It parses text the caller has read, with neither `zip` nor the file system: what the
//! design compiler (`show::design`) needs of this format.

use std::collections::BTreeMap;

use super::csv::{check_columns, data_lines, parse_colour, parse_position, split_cells};
use super::{Limit, ReadLimits, Result, SkybrushError};

/// Header of a static-formation CSV.
pub const FORMATION_HEADER: &str = "Name,x_m,y_m,z_m,Red,Green,Blue";

pub use swarmshow_core::show::samples::FormationPoint;

/// Parses a static-formation CSV (`Name,x_m,y_m,z_m[,Red,Green,Blue]`, header
/// optional); `origin` names the file in errors. Points in file order; names must
/// be non-empty and unique.
pub fn parse_formation_csv(origin: &str, text: &str) -> Result<Vec<FormationPoint>> {
    let limits = ReadLimits::default();
    let bad = |line: usize, message: String| SkybrushError::BadRow {
        file: origin.to_owned(),
        line,
        message,
    };
    let mut points = Vec::new();
    let mut lines_of: BTreeMap<String, usize> = BTreeMap::new();
    let mut cells = Vec::with_capacity(8);
    let mut first_row = true;
    let mut columns = None;
    for item in data_lines(origin, text, limits.max_line_bytes) {
        let (line, row) = item?;
        split_cells(row, &mut cells).map_err(|m| bad(line, m))?;
        if std::mem::take(&mut first_row) && cells[0].to_ascii_lowercase().starts_with("name") {
            continue;
        }
        check_columns(cells.len(), &mut columns, line, "name, x, y, z")
            .map_err(|m| bad(line, m))?;
        let name = cells[0].to_string();
        if name.is_empty() {
            return Err(bad(line, "empty name".into()));
        }
        if let Some(first) = lines_of.get(&name) {
            return Err(bad(
                line,
                format!("name `{name}` already used on line {first}"),
            ));
        }
        let position = parse_position(&cells[1..4]).map_err(|m| bad(line, m))?;
        let colour = if cells.len() == 7 {
            Some(parse_colour(&cells[4..7]).map_err(|m| bad(line, m))?)
        } else {
            None
        };
        if points.len() == limits.max_rows {
            return Err(SkybrushError::TooLarge {
                file: origin.to_owned(),
                what: Limit::Rows,
                found: limits.max_rows as u64 + 1,
                limit: limits.max_rows as u64,
            });
        }
        lines_of.insert(name.clone(), line);
        points.push(FormationPoint {
            name,
            position,
            colour,
        });
    }
    if points.is_empty() {
        return Err(SkybrushError::Empty {
            file: origin.to_owned(),
        });
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    //! Contract: a static-formation CSV is read with or without its header and colours,
    //! quoted names included; a duplicate or empty name, a wrong column count or a bad
    //! colour is refused naming the file and the line, and a file without points is refused.
    use super::*;

    #[test]
    fn formation_csv() {
        let text = "Name,x_m,y_m,z_m,Red,Green,Blue\r\n\"Drone, 1\",1.5,-2,3,255,0,0\r\n\r\nDrone 2,0,0,10,0,0,255\r\n";
        let points = parse_formation_csv("f.csv", text).unwrap();
        assert_eq!(
            points,
            [
                FormationPoint {
                    name: "Drone, 1".into(),
                    position: [1.5, -2.0, 3.0],
                    colour: Some([255, 0, 0])
                },
                FormationPoint {
                    name: "Drone 2".into(),
                    position: [0.0, 0.0, 10.0],
                    colour: Some([0, 0, 255])
                },
            ]
        );
        let plain = parse_formation_csv("g.csv", "p1,0,0,1\np2,1,0,1\n").unwrap();
        assert_eq!(plain[1].colour, None);
        let bad = |text: &str| match parse_formation_csv("h.csv", text) {
            Err(SkybrushError::BadRow {
                file,
                line,
                message,
            }) => {
                assert_eq!(file, "h.csv");
                (line, message)
            }
            other => panic!("{other:?}"),
        };
        let (line, message) = bad("name,x,y,z\na,0,0,0\n\na,1,1,1\n");
        assert_eq!(line, 4);
        assert!(message.contains("already used on line 2"), "{message}");
        assert_eq!(bad("a,0,0,0\nb,0,0\n").0, 2);
        assert!(bad("a,0,0,0,1,2,999\n").1.contains("Blue `999`"));
        assert!(bad(",0,0,0\n").1.contains("empty name"));
        assert!(matches!(
            parse_formation_csv("e.csv", "Name,x_m\n"),
            Err(SkybrushError::Empty { .. })
        ));
    }
}

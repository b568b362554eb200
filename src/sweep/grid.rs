//! A sweep's grid: a CSV whose header names the script's `index`
//! variables (`E,g,D0,seed,...`) and whose rows are cells. Columns that
//! are not index variables of the script are reference values (Table
//! A.3's flow, rho_b, C, ...), carried along for the collected table.

use std::collections::BTreeMap;

/// Variables and their values, in order.
pub type Vars = Vec<(String, String)>;

/// The script's `variable NAME index VALUE...` lines: name and first value,
/// in script order.
pub fn index_variables(script: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    for line in crate::input::lines::logical_lines(script) {
        let text = crate::input::lines::strip_comment(&line.text).to_string();
        let w: Vec<&str> = text.split_whitespace().collect();
        if w.len() >= 4
            && w[0] == "variable"
            && w[2] == "index"
            && !out.iter().any(|(n, _)| n == w[1])
        {
            out.push((w[1].to_string(), w[3].to_string()));
        }
    }
    out
}

/// One cell: its variables (the grid's, in column order) and the row's
/// reference columns.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    pub vars: Vec<(String, String)>,
    pub reference: BTreeMap<String, String>,
}

impl Cell {
    /// Its directory name: `E1e4_g0.1_D20` (D0 is written D), a variable
    /// and its value per grid column.
    pub fn name(&self) -> String {
        name_of(&self.vars)
    }
}

/// `E1e4_g0.1_D20` for the given variables.
pub fn name_of(vars: &[(String, String)]) -> String {
    let part = |(n, v): &(String, String)| {
        let n = if n == "D0" { "D" } else { n.as_str() };
        let v: String = v
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "+-.".contains(c) {
                    c
                } else {
                    '-'
                }
            })
            .collect();
        format!("{n}{v}")
    };
    vars.iter().map(part).collect::<Vec<_>>().join("_")
}

#[derive(Clone, Debug)]
pub struct Grid {
    /// The columns that are script variables, in header order.
    pub variables: Vec<String>,
    /// The other columns.
    pub reference: Vec<String>,
    pub cells: Vec<Cell>,
}

/// Read `text` (the grid file `path`) against the script's index variables.
pub fn parse(path: &str, text: &str, script_vars: &[(String, String)]) -> Result<Grid, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err(format!(
            "Grid {path} is empty: its first line names the variables"
        ));
    };
    let cols: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
    let is_var = |c: &str| script_vars.iter().any(|(n, _)| n == c);
    for (k, c) in cols.iter().enumerate() {
        if c.is_empty() {
            return Err(format!("Grid {path}: column {} has no name", k + 1));
        }
        if cols[..k].contains(c) {
            return Err(format!("Grid {path}: column {c} appears twice"));
        }
    }
    let variables: Vec<String> = cols.iter().filter(|c| is_var(c)).cloned().collect();
    if variables.is_empty() {
        let names: Vec<&str> = script_vars.iter().map(|(n, _)| n.as_str()).collect();
        return Err(format!(
            "Grid {path}: no column names an index variable of the script (it has: {})",
            names.join(", ")
        ));
    }
    let reference: Vec<String> = cols.iter().filter(|c| !is_var(c)).cloned().collect();
    let mut cells: Vec<Cell> = Vec::new();
    for (n, line) in lines {
        let vals: Vec<&str> = line.split(',').map(str::trim).collect();
        if vals.len() != cols.len() {
            return Err(format!(
                "Grid {path}:{}: {} values for {} columns",
                n + 1,
                vals.len(),
                cols.len()
            ));
        }
        let mut cell = Cell {
            vars: Vec::new(),
            reference: BTreeMap::new(),
        };
        for (c, v) in cols.iter().zip(&vals) {
            if is_var(c) {
                if v.is_empty() || v.contains(char::is_whitespace) {
                    return Err(format!(
                        "Grid {path}:{}: variable {c} needs one word as its value",
                        n + 1
                    ));
                }
                cell.vars.push((c.clone(), v.to_string()));
            } else {
                cell.reference.insert(c.clone(), v.to_string());
            }
        }
        if let Some(other) = cells.iter().find(|o| o.name() == cell.name()) {
            return Err(format!(
                "Grid {path}:{}: cell {} appears twice (with {:?})",
                n + 1,
                cell.name(),
                other.vars
            ));
        }
        cells.push(cell);
    }
    if cells.is_empty() {
        return Err(format!("Grid {path} has no cells"));
    }
    Ok(Grid {
        variables,
        reference,
        cells,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCRIPT: &str = "variable E index 1e4 # Pa\nvariable g index 0.1\nvariable D0 index 20\nvariable x equal 2\nvariable name index a b\n";

    #[test]
    fn the_scripts_index_variables_and_the_grids_columns() {
        let vars = index_variables(SCRIPT);
        assert_eq!(
            vars,
            [("E", "1e4"), ("g", "0.1"), ("D0", "20"), ("name", "a")]
                .map(|(a, b)| (a.to_string(), b.to_string()))
        );
        let g = parse(
            "t.csv",
            "E,g,D0,flow\n1e4,0.1,20,222.4\n1e4,0.1,7,\n",
            &vars,
        )
        .unwrap();
        assert_eq!(g.variables, ["E", "g", "D0"]);
        assert_eq!(g.reference, ["flow"]);
        assert_eq!(g.cells.len(), 2);
        assert_eq!(g.cells[0].name(), "E1e4_g0.1_D20");
        assert_eq!(g.cells[1].reference["flow"], "");
        let e = parse("t.csv", "x,flow\n1,2\n", &vars).unwrap_err();
        assert!(e.contains("no column names an index variable"), "{e}");
        let e = parse("t.csv", "E,g\n1e4\n", &vars).unwrap_err();
        assert_eq!(e, "Grid t.csv:2: 1 values for 2 columns");
        let e = parse("t.csv", "E\n1e4\n1e4\n", &vars).unwrap_err();
        assert!(e.contains("cell E1e4 appears twice"), "{e}");
        let e = parse("t.csv", "E\n\n", &vars).unwrap_err();
        assert!(e.contains("has no cells"), "{e}");
    }
}

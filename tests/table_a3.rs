//! Table A.3 of the thesis as data: golden/thesis/table_a3.csv holds every
//! row as printed (E, g, D0, flow and its deviation in kg/s, rho_b, the
//! Beverloo W0 without C, and C), the row without a flow kept empty.

mod common;

fn rows() -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(common::golden("thesis/table_a3.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("E,g,D0,flow,flow_sd,rho_b,W0,C"));
    lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn row<'a>(rows: &'a [Vec<String>], e: &str, g: &str, d0: &str) -> &'a [String] {
    let found: Vec<_> = rows
        .iter()
        .filter(|r| r[0] == e && r[1] == g && r[2] == d0)
        .collect();
    assert_eq!(found.len(), 1, "{e} {g} {d0}");
    found[0]
}

#[test]
fn every_row_of_table_a3_is_there_as_printed() {
    let rows = rows();
    // 15 (E, g) series of 6 to 8 outlets over the thesis's three pages.
    assert_eq!(rows.len(), 110);
    assert!(rows.iter().all(|r| r.len() == 8));
    let mut series: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r[0].as_str(), r[1].as_str()))
        .collect();
    series.dedup();
    assert_eq!(series.len(), 15);
    // First and last rows, a row printed in E notation, the 10 ⁷ .1g series.
    assert_eq!(
        row(&rows, "1e4", "1", "7").join(","),
        "1e4,1,7,157.1049,13.0693,5.5896,257.3013765,0.610587095"
    );
    assert_eq!(
        row(&rows, "1e4", "10", "20").join(","),
        "1e4,10,20,2.74E+03,36.4284,15.9201,13059.02329,0.21"
    );
    assert_eq!(
        row(&rows, "1e7", "10", "15").join(","),
        "1e7,10,15,1.43E+03,62.2718,4.3091,2235.697957,6.40E-01"
    );
    assert_eq!(
        row(&rows, "1e7", "0.1", "5").join(","),
        "1e7,0.1,5,23.9787,3.1132,4.2494,33.67069682,0.712153364"
    );
    // The run without a flow: W0 kept, flow, deviation and C missing.
    assert_eq!(
        row(&rows, "1e5", "1", "15").join(","),
        "1e5,1,15,,,4.6189,757.8183497,"
    );
    // C is W / W0 where both are printed in full.
    for r in &rows {
        let (Ok(w), Ok(w0), Ok(c)) = (
            r[3].parse::<f64>(),
            r[6].parse::<f64>(),
            r[7].parse::<f64>(),
        ) else {
            continue;
        };
        // Printed in full (no E notation, 9 digits) C agrees to rounding;
        // the rounded entries (1.43E+03, 0.21) to their last digit.
        let full = !r[3].contains('E') && r[7].len() >= 9;
        let tol = if full { 1e-6 } else { 0.03 };
        assert!((w / w0 - c).abs() <= tol * c, "{r:?}");
    }
}

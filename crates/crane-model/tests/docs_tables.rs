//! The tables of docs/controller.md §7 are copies of `crane_model::scenario`, which is where
//! the numbers live: every cell must equal the data (a changed cell or a dropped row fails).

use crane_model::controller::Law;
use crane_model::scenario::{
    ReferenceRow, ReferenceSource, Scenario, equations_table, paper_table1,
};

const DOC: &str = include_str!("../../../docs/controller.md");

/// The rows of the Markdown table that follows `heading`, as cells without the outer pipes.
fn table_after(heading: &str) -> Vec<Vec<String>> {
    let start = DOC
        .find(heading)
        .unwrap_or_else(|| panic!("docs/controller.md has no heading {heading:?}"));
    DOC[start..]
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2) // header and separator
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect()
}

fn label(row: &ReferenceRow) -> String {
    let law = match row.law {
        Law::Dobc => "",
        Law::Edc => "EDC ",
        Law::Pscdc => "PSCDC ",
    };
    let source = match row.source {
        ReferenceSource::Paper => "paper",
        ReferenceSource::Equations => "equations",
    };
    format!("{law}{} {source}", row.scenario.name())
}

fn cell(text: &str) -> Option<f64> {
    match text {
        "–" => None,
        t => Some(t.parse().unwrap_or_else(|_| panic!("not a number: {t:?}"))),
    }
}

#[test]
fn table_1_in_the_docs_is_the_scenario_data() {
    let rows = table_after("### 7.3 Table 1");
    let data: Vec<ReferenceRow> = paper_table1()
        .into_iter()
        .chain(equations_table())
        .collect();
    assert_eq!(rows.len(), data.len(), "one docs row per reference row");
    for row in &data {
        let want = label(row);
        let doc = rows
            .iter()
            .find(|r| r[0] == want)
            .unwrap_or_else(|| panic!("docs/controller.md §7.3 has no row {want:?}"));
        let cells: Vec<Option<f64>> = doc[1..].iter().map(|c| cell(c)).collect();
        let expected = [
            row.rise_time,
            row.theta_max_deg,
            row.theta_residual_deg,
            row.position_error_max,
            row.force_max,
            row.phi_d_error_max,
        ];
        assert_eq!(cells, expected, "{want}");
    }
}

#[test]
fn scenario_table_in_the_docs_is_the_scenario_data() {
    let rows = table_after("### 7.1 The scenarios");
    assert_eq!(rows.len(), Scenario::ALL.len());
    for (doc, s) in rows.iter().zip(Scenario::ALL) {
        assert_eq!(doc[0], s.name());
        assert_eq!(
            doc[1].split(',').next(),
            Some(&*i32::from(s.profile()).to_string())
        );
        assert_eq!(cell(&doc[2]), Some(s.payload_mass()), "{}", s.name());
        assert_eq!(cell(&doc[3]), Some(s.target()), "{}", s.name());
    }
}

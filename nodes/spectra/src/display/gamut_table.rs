//! The out-of-gamut table of a display conversion: `count,out_of_gamut,fraction`.

use specgraph_types::{Cell, Table};

/// The one-row table `count,out_of_gamut,fraction` (fraction 0 for no samples).
pub fn gamut_table(count: usize, out: usize) -> Table {
    Table {
        columns: vec!["count".into(), "out_of_gamut".into(), "fraction".into()],
        rows: vec![vec![
            Cell::Num(count as f64),
            Cell::Num(out as f64),
            Cell::Num(if count == 0 {
                0.0
            } else {
                out as f64 / count as f64
            }),
        ]],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fraction_is_out_over_count_and_zero_for_nothing() {
        let t = gamut_table(4, 1);
        assert_eq!(t.columns, ["count", "out_of_gamut", "fraction"]);
        assert_eq!(
            t.rows,
            vec![vec![Cell::Num(4.0), Cell::Num(1.0), Cell::Num(0.25)]]
        );
        assert_eq!(gamut_table(0, 0).rows[0][2], Cell::Num(0.0));
    }
}

//! Unit tests of the table readers.

use super::*;

#[test]
fn reads_the_common_writers() {
    // pandas.to_csv with its index column.
    let t = parse_table(",r,z,omega\n0,0.5,0.1,1.0\n1,0.6,0.1,0.5\n", "a.csv").unwrap();
    assert_eq!(t.names, ["", "r", "z", "omega"]);
    // numpy.savetxt with header= and comments='# '.
    let t = parse_table("# r z omega\n5.0e-01 1.0e-01 1.0e+00\n", "a.txt").unwrap();
    assert_eq!(t.names, ["r", "z", "omega"]);
    assert_eq!(t.rows[0], (2, vec![0.5, 0.1, 1.0]));
    // Tabs, comments and blank lines.
    let t = parse_table("# made by hand\nx\tz\tv\n\n1\t2\t3\n# end\n", "b.tsv").unwrap();
    assert_eq!(t.names, ["x", "z", "v"]);
    assert_eq!(t.rows, vec![(4, vec![1.0, 2.0, 3.0])]);
}

#[test]
fn malformed_rows_name_their_line() {
    let e = parse_table("r,z,omega\n1,2\n", "c.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("c.csv:2") && e.contains("2 fields"), "{e}");
    let e = parse_table("r,z,omega\n1,2,x\n", "c.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`x` is not a number"), "{e}");
    let e = parse_table("1,2,3\n", "c.csv").unwrap_err().to_string();
    assert!(e.contains("no header"), "{e}");
}

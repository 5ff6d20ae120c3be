//! Printed formulas that are not tables: the closed forms of Chapter VII, written in the
//! derived objects, and the way the FORTRAN main program calls FORCE. Each is evaluated to
//! a matrix and compared with the derived one exactly; a disagreement needs an erratum whose
//! `entry` is the formula's, whose `printed` evaluates to the printed formula and whose
//! `derived` evaluates to the derived object.

use ked_codegen::matrix::Matrix;
use ked_codegen::parse::{parse, parse_with};
use ked_codegen::poly::{Poly, Var};

use super::{agree, element, Erratum};

/// How a formula's text is read.
#[derive(Clone, Copy, Debug)]
pub enum Reading {
    /// A linear combination of derived objects (by their keys; `L_vec` is the vector (L),
    /// `L` the length), evaluated entry by entry.
    Objects,
    /// Assignments `x1ddot = …, y1ddot = …` substituted into the derived (Q_T).
    ForceArguments,
}

pub struct Formula {
    pub equation: &'static str,
    /// The name an erratum uses in its `entry`.
    pub entry: &'static str,
    pub source_lines: &'static str,
    /// As printed, in the notation of `reading`.
    pub printed: &'static str,
    pub reading: Reading,
    /// The derived object the formula stands for.
    pub object: &'static str,
    /// The printed formula is the transpose of the object: a coefficient of the row form
    /// (S)^T X of (7.22), (7.23), (7.27), whose transpose is the coefficient of (S).
    pub transposed: bool,
}

/// The printed formulas, transcribed here (OCR dots read as the text prints them).
pub const FORMULAS: &[Formula] = &[
    Formula {
        equation: "7.24",
        entry: "M_D",
        source_lines: "1192",
        printed: "m*M + m*B",
        reading: Reading::Objects,
        object: "M_D",
        transposed: false,
    },
    Formula {
        equation: "7.25",
        entry: "A_D",
        source_lines: "1194",
        printed: "m*A - m*A_transpose",
        reading: Reading::Objects,
        object: "A_D",
        transposed: false,
    },
    // The unnumbered line printed right after (7.25).
    Formula {
        equation: "7.25",
        entry: "K_D",
        source_lines: "1196",
        printed: "K - thetadot^2*M_D + thetaddot*A_D",
        reading: Reading::Objects,
        object: "K_D",
        transposed: false,
    },
    Formula {
        equation: "7.26",
        entry: "Q",
        source_lines: "1198-1200",
        printed: "m*y1dot*thetadot*E - m*x1ddot*E - m*x1dot*thetadot*G - m*y1ddot*G + m*thetadot^2*N - m*thetaddot*L_vec",
        reading: Reading::Objects,
        object: "Q",
        transposed: false,
    },
    Formula {
        equation: "7.28",
        entry: "gyroscopic",
        source_lines: "1209",
        printed: "-2*thetadot*A_D",
        reading: Reading::Objects,
        object: "gyroscopic",
        transposed: false,
    },
    Formula {
        equation: "7.29",
        entry: "K_D",
        source_lines: "1213",
        printed: "K - thetadot^2*M_D - thetaddot*A_D",
        reading: Reading::Objects,
        object: "K_D",
        transposed: false,
    },
    // The row form (7.22), (7.23), (7.27): (S'')^T X + (S')^T Y + (S)^T Z = (Q)^T, whose
    // transposes are the coefficients of (7.28). The printed (S-dot) before [M_D] in (7.23)
    // and (7.27) and (s-dot) before [M] in (7.21), (7.22) are dots lost in the scan (the
    // terms come from (7.12), (7.17) in S-double-dot); the audit compares the coefficients.
    Formula {
        equation: "7.22",
        entry: "coefficient of (sddot)^T",
        source_lines: "1174-1180",
        printed: "m*M + m*B",
        reading: Reading::Objects,
        object: "M_D",
        transposed: true,
    },
    Formula {
        equation: "7.22",
        entry: "coefficient of (sdot)^T",
        source_lines: "1174-1180",
        printed: "m*thetadot*A - m*thetadot*A_transpose + m*thetadot*A - m*thetadot*A_transpose",
        reading: Reading::Objects,
        object: "gyroscopic",
        transposed: true,
    },
    Formula {
        equation: "7.22",
        entry: "coefficient of (s)^T",
        source_lines: "1174-1180",
        printed: "K - m*thetaddot*A_transpose - m*thetadot^2*M - m*thetadot^2*B + m*thetaddot*A",
        reading: Reading::Objects,
        object: "K_D",
        transposed: true,
    },
    Formula {
        equation: "7.22",
        entry: "right-hand side",
        source_lines: "1178-1180",
        printed: "m*y1dot*thetadot*E - m*x1ddot*E - m*x1dot*thetadot*G - m*y1ddot*G + m*thetadot^2*N - m*thetaddot*L_vec",
        reading: Reading::Objects,
        object: "Q",
        transposed: false,
    },
    // (7.21) is (7.22) with every term on one side: its coefficient of (s)^T, negated.
    Formula {
        equation: "7.21",
        entry: "coefficient of (s)^T, negated",
        source_lines: "1165-1171",
        printed: "-(m*thetaddot*A_transpose + m*thetadot^2*M + m*thetadot^2*B - m*thetaddot*A - K)",
        reading: Reading::Objects,
        object: "K_D",
        transposed: true,
    },
    Formula {
        equation: "7.21",
        entry: "coefficient of (sdot)^T, negated",
        source_lines: "1165-1171",
        printed: "-(-m*thetadot*A + m*thetadot*A_transpose - m*thetadot*A + m*thetadot*A_transpose)",
        reading: Reading::Objects,
        object: "gyroscopic",
        transposed: true,
    },
    Formula {
        equation: "7.23",
        entry: "coefficient of (Sddot)^T",
        source_lines: "1182-1184",
        printed: "m*M + m*B",
        reading: Reading::Objects,
        object: "M_D",
        transposed: true,
    },
    Formula {
        equation: "7.23",
        entry: "coefficient of (Sdot)^T",
        source_lines: "1182-1184",
        printed: "m*thetadot*A - m*thetadot*A_transpose + m*thetaddot*A - m*thetaddot*A_transpose",
        reading: Reading::Objects,
        object: "gyroscopic",
        transposed: true,
    },
    Formula {
        equation: "7.23",
        entry: "coefficient of (S)^T",
        source_lines: "1184-1185",
        printed: "K - m*thetaddot*A_transpose - m*thetadot^2*M - m*thetadot^2*B + m*thetaddot*A",
        reading: Reading::Objects,
        object: "K_D",
        transposed: true,
    },
    Formula {
        equation: "7.23",
        entry: "right-hand side",
        source_lines: "1185-1187",
        printed: "m*y1dot*thetadot*E - m*x1ddot*E - m*x1dot*thetadot*G - m*y1ddot*G + m*thetadot^2*N - m*thetaddot*L_vec",
        reading: Reading::Objects,
        object: "Q",
        transposed: false,
    },
    Formula {
        equation: "7.27",
        entry: "coefficient of (Sdot)^T",
        source_lines: "1205",
        printed: "2*thetadot*A_D",
        reading: Reading::Objects,
        object: "gyroscopic",
        transposed: true,
    },
    Formula {
        equation: "7.27",
        entry: "coefficient of (S)^T",
        source_lines: "1205",
        printed: "K - thetadot^2*M_D + thetaddot*A_D",
        reading: Reading::Objects,
        object: "K_D",
        transposed: true,
    },
    // FORCE computes (F.8) in the rates of x1dot, y1dot (its S, T); the main program passes
    // CAX = ACX cos θ + ACY sin θ and CAY = −ACX sin θ + ACY cos θ, the acceleration of node 1
    // resolved in the element frame (lines 5139–5143, call at 5152).
    Formula {
        equation: "G:FORCE",
        entry: "arguments S, T",
        source_lines: "5139-5152",
        printed: "x1ddot = ax1, y1ddot = ay1",
        reading: Reading::ForceArguments,
        object: "Q_accel_T",
        transposed: false,
    },
];

/// The derived object of that key (`L_vec` for (L)).
fn object(key: &str) -> Option<Matrix> {
    element().object(if key == "L_vec" { "L" } else { key })
}

/// Evaluates a formula's text.
pub fn evaluate(reading: Reading, text: &str) -> Result<Matrix, String> {
    match reading {
        Reading::Objects => {
            // Every name that is an object key must be one object shape; find it first.
            let names: Vec<&str> = text
                .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .filter(|w| w.chars().next().is_some_and(|c| c.is_ascii_alphabetic()))
                .collect();
            let objects: Vec<(String, Matrix)> = names
                .iter()
                .filter(|n| Var::from_name(n).is_none())
                .map(|n| {
                    object(n)
                        .map(|m| (n.to_string(), m))
                        .ok_or_else(|| format!("'{n}' is neither a symbol nor an object"))
                })
                .collect::<Result<_, _>>()?;
            let (rows, cols) = objects.first().map(|(_, m)| (m.rows(), m.cols())).ok_or("no object in the formula")?;
            if objects.iter().any(|(_, m)| (m.rows(), m.cols()) != (rows, cols)) {
                return Err(format!("objects of different sizes in '{text}'"));
            }
            let mut out = Matrix::zeros(rows, cols);
            for i in 0..rows {
                for j in 0..cols {
                    let resolve = |name: &str| {
                        objects
                            .iter()
                            .find(|(n, _)| n == name)
                            .map(|(_, m)| m.get(i, j).clone())
                            .or_else(|| Var::from_name(name).map(Poly::var))
                    };
                    out.set(i, j, parse_with(text, &resolve).map_err(|e| format!("'{text}': {e}"))?);
                }
            }
            Ok(out)
        }
        Reading::ForceArguments => {
            let mut q = element().object("Q_T").unwrap();
            for assignment in text.split(',') {
                let (name, value) = assignment.split_once('=').ok_or_else(|| format!("'{assignment}' is not 'name = value'"))?;
                let var = Var::from_name(name.trim()).ok_or_else(|| format!("unknown symbol '{}'", name.trim()))?;
                if !matches!(var, Var::X1DDot | Var::Y1DDot) {
                    return Err(format!("only x1ddot and y1ddot are FORCE's S and T, not '{}'", name.trim()));
                }
                let value = parse(value.trim()).map_err(|e| format!("'{value}': {e}"))?;
                q = q.map(|p| p.substitute(var, &value).unwrap());
            }
            Ok(q)
        }
    }
}

pub fn matrices_agree(a: &Matrix, b: &Matrix) -> bool {
    (a.rows(), a.cols()) == (b.rows(), b.cols()) && a.entries().iter().zip(b.entries()).all(|(x, y)| agree(x, y))
}

/// The first entries where two matrices differ, for messages.
pub fn differences(a: &Matrix, b: &Matrix, max: usize) -> String {
    let mut out = Vec::new();
    for i in 0..a.rows() {
        for j in 0..a.cols() {
            if !agree(a.get(i, j), b.get(i, j)) && out.len() < max {
                out.push(format!("({}, {}): {} vs {}", i + 1, j + 1, a.get(i, j), b.get(i, j)));
            }
        }
    }
    out.join("; ")
}

pub struct FormulaAudit {
    pub agrees: bool,
    /// The erratum that covers the disagreement (index into the errata).
    pub erratum: Option<usize>,
    pub failures: Vec<String>,
}

/// Audits one formula against the errata `mine` that name it.
pub fn audit_formula(f: &'static Formula, mine: &[usize], all: &[Erratum]) -> FormulaAudit {
    let mut failures = Vec::new();
    let where_ = format!("{} {}", f.equation, f.entry);
    let printed = evaluate(f.reading, f.printed).unwrap_or_else(|e| panic!("{where_}: {e}"));
    let derived = element().object(f.object).unwrap();
    let derived = if f.transposed { derived.transpose() } else { derived };
    let agrees = matrices_agree(&printed, &derived);
    if mine.len() > 1 {
        failures.push(format!("{where_}: {} errata, one expected", mine.len()));
    }
    let erratum = mine.first().copied();
    match (agrees, erratum) {
        (true, None) => {}
        (true, Some(_)) => failures.push(format!("{where_}: the erratum describes no disagreement (the printed formula holds)")),
        (false, None) => failures.push(format!(
            "{where_}: printed '{}' disagrees with the derived {} and no erratum: {}",
            f.printed,
            f.object,
            differences(&printed, &derived, 3)
        )),
        (false, Some(k)) => {
            let e = &all[k];
            match evaluate(f.reading, &e.printed) {
                Ok(m) if matrices_agree(&m, &printed) => {}
                Ok(m) => failures.push(format!(
                    "{where_}: the erratum's printed '{}' is not the printed formula: {}",
                    e.printed,
                    differences(&m, &printed, 2)
                )),
                Err(err) => failures.push(format!("{where_}: erratum printed: {err}")),
            }
            match evaluate(f.reading, &e.derived) {
                Ok(m) if matrices_agree(&m, &derived) => {}
                Ok(m) => failures.push(format!(
                    "{where_}: the erratum's derived '{}' is not the derived {}: {}",
                    e.derived,
                    f.object,
                    differences(&m, &derived, 2)
                )),
                Err(err) => failures.push(format!("{where_}: erratum derived: {err}")),
            }
        }
    }
    FormulaAudit { agrees, erratum, failures }
}

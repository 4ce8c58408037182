//! The report's verdict sections, from the claim records: the claims not met, the verdicts
//! that depend on which rows are counted, and where and why we differ from the paper.

use super::claims::Claim;
use super::figures::Beyond;
use super::report::{number, test_text};
use std::fmt::Write as _;

/// The lines under the title: the claims not met, and those whose verdict depends on which
/// rows are counted.
pub fn summary_markdown(claims: &[Claim]) -> String {
    let mut md = String::new();
    let unmet: Vec<&Claim> = claims.iter().filter(|c| !c.met).collect();
    let _ = writeln!(md, "Not met ({} of {}):\n", unmet.len(), claims.len());
    for c in &unmet {
        let _ = writeln!(
            md,
            "- {}: {} ({} = {})",
            c.source,
            c.text,
            c.quantity,
            number(c.ours)
        );
    }
    let depends: Vec<&Claim> = claims
        .iter()
        .filter(|c| c.verdict_depends_on_rows())
        .collect();
    if !depends.is_empty() {
        let _ = writeln!(
            md,
            "\nVerdicts that depend on which rows are counted (computed both ways):\n"
        );
        for c in depends {
            if let Some(a) = &c.alternative {
                let _ = writeln!(
                    md,
                    "- {}: {}: {} with every row, {} {} ({})",
                    c.source,
                    c.text,
                    number(c.ours),
                    number(a.ours),
                    a.rows,
                    if a.met { "met" } else { "not met" }
                );
            }
        }
    }
    md.push('\n');
    md
}

/// "Where and why we differ from the paper", from the claims not met and the stiffness terms.
pub fn differences_markdown(claims: &[Claim], beyond: &Beyond) -> String {
    let mut md = String::from("## Where and why we differ from the paper\n\n");
    let unmet = |keep: &dyn Fn(&Claim) -> bool| -> Vec<&Claim> {
        claims.iter().filter(|c| !c.met && keep(c)).collect()
    };
    let is_gain = |c: &Claim| c.quantity.starts_with("K_");
    let is_error = |c: &Claim| {
        c.quantity.starts_with("mean of") || c.quantity.starts_with("standard deviation of")
    };
    let is_goal_range = |c: &Claim| c.quantity.starts_with("ends of the paper's goal range");
    for c in unmet(&is_goal_range) {
        let _ = writeln!(md, "**The paper's goal range lies partly outside our arm.** {:.0} of its ends lie beyond what our 1DOF arm reaches ({}). Its errors were measured on goals our arm does not have, so Tables II and IV compare different goal sets.\n", c.ours, c.context);
    }
    let gains = unmet(&is_gain);
    if !gains.is_empty() {
        let _ = writeln!(
            md,
            "**PPS gains.** {} of the gains are not of the paper's order in every seed:\n",
            gains.len()
        );
        for c in &gains {
            md.push_str(&against_paper(c));
        }
        if let (Some(first), Some(last)) =
            (beyond.co_contraction.first(), beyond.co_contraction.last())
        {
            let slope = (last.3 - first.3) / (last.0 - first.0);
            let _ = writeln!(md, "\nWhy K_k: at 0 rad, raising both activations by 1 N changes this arm's stiffness by {slope:.4} N m/rad (elastic term {:.4} to {:.4}, geometric {:.4} to {:.4} N m/rad over activations {} to {}), so activation per unit stiffness, what K_k fits, is of order 1/{:.4} = {:.1} N per N m/rad.", first.1, last.1, first.2, last.2, first.0, last.0, slope.abs(), 1.0 / slope.abs().max(1e-12));
        }
        md.push('\n');
    }
    let errors = unmet(&is_error);
    if !errors.is_empty() {
        let _ = writeln!(md, "**Errors and their spread (Tables II and IV).** Not of the paper's order in every seed:\n");
        for c in &errors {
            md.push_str(&against_paper(c));
        }
        md.push('\n');
    }
    let others = unmet(&|c| !is_gain(c) && !is_error(c) && !is_goal_range(c));
    if !others.is_empty() {
        let _ = writeln!(md, "**Statements about the figures and the conclusion.**\n");
        for c in &others {
            let _ = writeln!(
                md,
                "- {} {}: {} = {} against {} ({})",
                c.source,
                c.text,
                c.quantity,
                number(c.ours),
                test_text(c.test),
                c.context
            );
        }
        md.push('\n');
    }
    md
}

/// A claim not met as a list item: ours, its context, and how many times the paper's it is.
fn against_paper(c: &Claim) -> String {
    format!(
        "- {} {}: ours {} ({}), {:.2}x the paper's\n",
        c.source,
        c.text,
        number(c.ours),
        c.context,
        c.ratio_to_paper.unwrap_or(f64::NAN)
    )
}

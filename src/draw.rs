//! A plain SVG drawing of a rig in its current pose: limbs, joints, muscle paths.

use crate::arm::Rig;
use crate::math::{Real, Vector};
use std::fmt::Write as _;

/// Pixels per metre of the drawing.
const SCALE_PX_PER_M: Real = 500.0;

/// An SVG picture of the rig's limbs (grey), joints (black dots) and muscles (red, width by
/// tension), with the muscle names, in the current pose. World +y points up in the picture.
#[must_use]
pub fn arm_svg(rig: &Rig) -> String {
    let spec = rig.spec();
    let bodies = &rig.world.bodies;
    let mut segments: Vec<(Vector, Vector)> = Vec::new();
    for body_spec in &spec.bodies {
        if let Some(body) = rig.body(&body_spec.name).and_then(|h| bodies.get(h)) {
            let pose = body.position();
            segments.push((
                pose.transform_point(Vector::ZERO),
                pose.transform_point(Vector::new(body_spec.length_m, 0.0)),
            ));
        }
    }
    let mut muscles: Vec<(String, Vec<Vector>, Real)> = Vec::new();
    for muscle in rig
        .muscle_handles()
        .iter()
        .filter_map(|&h| rig.muscles.get(h))
    {
        let points = muscle
            .attachments()
            .iter()
            .filter_map(|a| {
                bodies
                    .get(a.body)
                    .map(|b| b.position().transform_point(a.local_point))
            })
            .collect();
        muscles.push((muscle.name().to_string(), points, muscle.tension()));
    }
    let reach: Real = spec.bodies.iter().map(|b| b.length_m).sum::<Real>() + 0.15;
    let size = 2.0 * reach * SCALE_PX_PER_M;
    let to_px = |p: Vector| {
        (
            (p.x + reach) * SCALE_PX_PER_M,
            (reach - p.y) * SCALE_PX_PER_M,
        )
    };
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{size:.0}" height="{size:.0}" viewBox="0 0 {size:.0} {size:.0}">"#
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        svg,
        r#"<text x="10" y="24" font-family="sans-serif" font-size="16">{} — angles (rad): {}</text>"#,
        xml_escape(&spec.name),
        (0..rig.joints().len())
            .map(|j| rig.joint_angle(j))
            .zip(spec.joint_names())
            .map(|(a, n)| match a {
                Some(a) => format!("{n} {a:.6}"),
                None => format!("{n} (not in the world)"),
            })
            .collect::<Vec<_>>()
            .join(", ")
    );
    for (a, b) in &segments {
        let ((x1, y1), (x2, y2)) = (to_px(*a), to_px(*b));
        let _ = writeln!(
            svg,
            r##"<line x1="{x1:.2}" y1="{y1:.2}" x2="{x2:.2}" y2="{y2:.2}" stroke="#888" stroke-width="10" stroke-linecap="round"/>"##
        );
    }
    for (name, points, tension) in &muscles {
        let path: Vec<String> = points
            .iter()
            .map(|p| {
                let (x, y) = to_px(*p);
                format!("{x:.2},{y:.2}")
            })
            .collect();
        let width = 1.0 + 4.0 * tension.min(2.0);
        let _ = writeln!(
            svg,
            r##"<polyline points="{}" fill="none" stroke="#c0392b" stroke-width="{width:.2}"><title>{} T = {tension:.6} N</title></polyline>"##,
            path.join(" "),
            xml_escape(name)
        );
        if let (Some(first), Some(last)) = (points.first(), points.last()) {
            let (x, y) = to_px((*first + *last) * 0.5);
            let _ = writeln!(
                svg,
                r##"<text x="{x:.2}" y="{y:.2}" font-family="sans-serif" font-size="12" fill="#c0392b">{}</text>"##,
                xml_escape(name)
            );
        }
    }
    let mut joint_points = vec![Vector::ZERO];
    for joint in &spec.joints {
        if let Some(parent) = rig.body(&joint.parent).and_then(|h| bodies.get(h)) {
            joint_points.push(
                parent
                    .position()
                    .transform_point(Vector::from(joint.parent_anchor)),
            );
        }
    }
    for p in joint_points {
        let (x, y) = to_px(p);
        let _ = writeln!(
            svg,
            r#"<circle cx="{x:.2}" cy="{y:.2}" r="6" fill="black"/>"#
        );
    }
    svg.push_str("</svg>\n");
    svg
}

fn xml_escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

//! `facebake list`: the rig's muscles, the AUs, expressions, emotions and patterns.

use clap::Args;

use crate::error::Result;
use crate::input::facs::Region;
use crate::input::Inputs;
use crate::model::timing::Pattern;

#[derive(Args, Debug)]
pub struct ListArgs {
    #[command(flatten)]
    pub inputs: Inputs,
}

/// Prints the lists.
pub fn run(a: &ListArgs) -> Result<()> {
    let l = a.inputs.load()?;
    crate::say!(
        "Muscles of the rig `{}` ({} + jaw), seed section 2.3.3; k_max (k_min) = the rate the M_ (M_..._relax) target holds at weight 1:",
        l.model.name,
        l.model.muscles.len()
    );
    let ranges = crate::bake::targets::rate_ranges(&l.facs, &l.model);
    for m in &l.model.muscles {
        let kind = l.facs.muscle(&m.kind).expect("resolved");
        let (k_max, k_min) = ranges.get(&m.kind).copied().unwrap_or((1.0, 0.0));
        let range = if k_min < 0.0 { format!("{k_max} ({k_min})") } else { format!("{k_max}") };
        crate::say!(
            "  {:<44} {:<9} {:<6} k_max {:<12} {} vertices  ({}) [{}]",
            m.name,
            format!("{:?}", kind.model).to_lowercase(),
            m.region.name(),
            range,
            m.vertices.len(),
            kind.name,
            kind.source
        );
    }
    if let Some(j) = &l.model.jaw {
        crate::say!(
            "  {:<44} {:<9} {:<6} {} skin + {} rigid vertices; also sideways and thrust{}",
            "jaw",
            "jaw",
            "lower",
            j.region.len(),
            j.rigid.len(),
            if j.seal.is_some() { ", the lips' seal" } else { "" }
        );
    }
    for (eye, side) in l.model.eyes.iter().zip(["L", "R"]) {
        if let Some(eye) = eye {
            crate::say!(
                "  {:<44} {:<9} {:<6} {} vertices turn (gaze)",
                format!("eye_{side}"),
                "eye",
                "middle",
                eye.vertices.len()
            );
        }
    }
    crate::say!(
        "\nAction Units (Table 1 and reconstructions; weight 1.0 = the rates shown, the jaw and eyes in degrees):"
    );
    let mut aus: Vec<_> = l.facs.action_units.iter().collect();
    aus.sort_by_key(|a| a.au);
    for a in aus {
        let mut rates: Vec<_> = a.rates.iter().map(|(k, r)| format!("{k} {r}")).collect();
        let added = l.model.action_unit_additions.get(&a.au).into_iter().flatten();
        rates.extend(added.map(|(k, r)| {
            format!("+ {k} {r} (rig{})", if l.facs.shared_by_sides(a, k) { ", half on each side" } else { "" })
        }));
        crate::say!("  AU{:<3} {:<22} {:<60} [{}]", a.au, a.name, rates.join(", "), a.source);
    }
    crate::say!(
        "\nBasic expressions (Table 3 rates, Table 4 appearance times in s: shortest / representative / longest):"
    );
    for e in &l.facs.expressions {
        let a = e.appearance_s;
        let rates: Vec<_> = e.rates.iter().map(|(k, r)| format!("{k} {r}")).collect();
        crate::say!(
            "  {:<10} {:>4.2} / {:>4.2} / {:>4.2}   {}",
            e.id,
            a.shortest,
            a.representative,
            a.longest,
            rates.join(", ")
        );
    }
    crate::say!("\nEmotions (Table 2: upper / middle / lower region expressions):");
    for e in &l.facs.emotions {
        let r: Vec<_> = Region::ALL.iter().map(|&g| e.regions[g as usize].as_str()).collect();
        crate::say!("  {:>2} {:<17} {:<14} {:<30} [{}]", e.number, e.id, e.ja, r.join(" / "), e.source);
    }
    for set in crate::bake::targets::TargetSet::ALL {
        let Some(table) = set.recipes() else { continue };
        crate::say!("\nFace set `{}` (--sets {}): {}; sources:", table.name, table.name, table.title);
        for source in &table.sources {
            crate::say!("  - {source}");
        }
        for shape in &table.shapes {
            let terms: Vec<_> = shape.recipe.iter().map(|(k, w)| format!("{k} {w}")).collect();
            let with = shape.with.as_ref().map(|b| format!(" (corrective, with {b})")).unwrap_or_default();
            let recipe = if terms.is_empty() { "rest".to_string() } else { terms.join(", ") };
            crate::say!("  {:<20} {recipe}{with}", shape.name);
        }
    }
    crate::say!("\nTime-variation patterns (Fig. 7; docs/MODEL.md):");
    for p in Pattern::ALL {
        crate::say!("  {:<4} {}", p.name(), p.description());
    }
    Ok(())
}

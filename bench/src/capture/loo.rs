//! Leave-one-out scoring of a merge (issue 14), for real photographs with no ground truth:
//! predict a held-out exposure's codes from the merge of the others through the response.

/// Leave-one-out score of a merge (issue 14), needing no ground truth: predict a held-out
/// exposure's 8-bit codes from a radiance map `radiance` (merged from the other exposures)
/// through the response `ln_response[c][z]` (ln relative exposure per code, 256 codes), with
/// one global scale per channel fitted as the median of g(Z) − ln(E·Δt) over the scored pixels,
/// and return the mean absolute code error over every channel of the pixels whose held-out code
/// is in 10..=245 (`margin` pixels from each border left out: alignment's shifted-in borders).
/// The predicted code is the response's inverse, linear between codes, on its running maximum
/// (a fitted curve need not be monotone at its ends).
pub fn loo_code_error(
    held: &[u16],
    radiance: &[f32],
    ln_response: &[Vec<f64>],
    time: f64,
    (width, height): (usize, usize),
    margin: usize,
) -> Result<f64, String> {
    let ch = ln_response.len();
    if ch == 0 || held.len() != width * height * ch || radiance.len() != held.len() {
        return Err(format!(
            "sizes differ: {} codes, {} radiance values, {width}×{height}×{ch}",
            held.len(),
            radiance.len()
        ));
    }
    let (mut sum, mut count) = (0.0f64, 0usize);
    for (c, g) in ln_response.iter().enumerate() {
        if g.len() != 256 {
            return Err(format!("the response has {} codes, not 256", g.len()));
        }
        let mut running = f64::NEG_INFINITY;
        let mono: Vec<f64> = g
            .iter()
            .map(|&v| {
                running = running.max(v);
                running
            })
            .collect();
        let scored = |p: usize| {
            let (x, y) = (p % width, p / width);
            let z = held[p * ch + c];
            let e = radiance[p * ch + c];
            (margin..width.saturating_sub(margin)).contains(&x)
                && (margin..height.saturating_sub(margin)).contains(&y)
                && (10..=245).contains(&z)
                && e.is_finite()
                && e > 0.0
        };
        let mut offsets: Vec<f64> = (0..width * height)
            .filter(|&p| scored(p))
            .map(|p| {
                g[usize::from(held[p * ch + c])] - (f64::from(radiance[p * ch + c]) * time).ln()
            })
            .collect();
        if offsets.is_empty() {
            continue;
        }
        offsets.sort_by(f64::total_cmp);
        let ln_s = offsets[offsets.len() / 2];
        for p in (0..width * height).filter(|&p| scored(p)) {
            let x = (f64::from(radiance[p * ch + c]) * time).ln() + ln_s;
            let pred = if x <= mono[0] {
                0.0
            } else if x >= mono[255] {
                255.0
            } else {
                // The last code whose value is ≤ x, then linear to the next.
                let z = mono.partition_point(|&v| v <= x) - 1;
                let step = mono[z + 1] - mono[z];
                z as f64
                    + if step > 0.0 {
                        (x - mono[z]) / step
                    } else {
                        0.0
                    }
            };
            sum += (pred - f64::from(held[p * ch + c])).abs();
            count += 1;
        }
    }
    if count == 0 {
        return Err("no pixel of the held-out exposure has codes in 10..=245".into());
    }
    Ok(sum / count as f64)
}

#[cfg(test)]
mod tests {
    #[test]
    fn leave_one_out_is_small_with_the_true_response_and_large_with_a_wrong_one() {
        // The score's own check, on brackets with known truth (no sensor noise, 8-bit codes):
        // merging the others through the true response and predicting the middle exposure
        // must reproduce its codes to well under a code (quantisation of a uniform error is
        // ~0.25 codes mean); `Linear` (the wrong model) must be many codes off.
        use specgraph_core::{Cell, EvalContext, Inputs, Node, SpectralGrid, Value};
        use specgraph_nodes::capture::hdr_merge::{Align, HdrMerge, Response};
        use specgraph_nodes::capture::synthetic_capture::SyntheticCapture;
        use specgraph_nodes::capture::synthetic_files::table_csv;
        let dir = tempfile::tempdir().unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, dir.path());
        let node = SyntheticCapture {
            width: 128,
            height: 64,
            folder: "".into(),
            spectral_truth: false,
            full_well: 1e15,
            read_noise: 0.0,
            ..Default::default()
        };
        let mut o = node.evaluate(&ctx, &Inputs::new()).unwrap();
        let (Some(Value::Exposures(stack)), Some(Value::Table(resp))) =
            (o.take("exposures"), o.take("response"))
        else {
            panic!()
        };
        std::fs::write(dir.path().join("true.csv"), table_csv(&resp)).unwrap();
        let k = stack.exposures.len() / 2;
        let mut others = stack.clone();
        let held = others.exposures.remove(k);
        let score = |response: &Response| {
            let node = HdrMerge {
                response: response.clone(),
                align: Align::None,
                ..Default::default()
            };
            let (img, table, _) = node.run(&others, dir.path()).unwrap();
            let g: Vec<Vec<f64>> = (1..4)
                .map(|c| {
                    table
                        .rows
                        .iter()
                        .map(|r| match r[c] {
                            Cell::Num(v) => v.ln(),
                            _ => f64::NAN,
                        })
                        .collect()
                })
                .collect();
            super::loo_code_error(&held.data, &img.data, &g, held.time, (128, 64), 0).unwrap()
        };
        let truth = score(&Response::Csv("true.csv".into()));
        let linear = score(&Response::Linear);
        assert!(truth < 0.6, "true response: {truth} codes");
        assert!(linear > 5.0, "Linear: {linear} codes");
        assert!(score(&Response::default()) < 1.5);
    }
}

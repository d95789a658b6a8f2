//! Latency bookkeeping per hop: HdrHistograms in microseconds, summarised in
//! milliseconds. Pure: callers measure, this only counts.

use hdrhistogram::Histogram;
use serde::Serialize;

/// Longest latency kept exactly; anything above is saturated to it.
const MAX_US: u64 = 60_000_000;

/// One hop's latencies.
#[derive(Debug, Clone)]
pub(crate) struct HopLatency {
    histogram: Histogram<u64>,
}

impl Default for HopLatency {
    fn default() -> Self {
        HopLatency {
            // 3 significant digits over 1 µs … 60 s: bounded memory.
            histogram: Histogram::new_with_bounds(1, MAX_US, 3).expect("constant, valid bounds"),
        }
    }
}

/// Summary of one hop, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub(crate) struct LatencyMs {
    /// Samples.
    pub count: u64,
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Worst.
    pub max: f64,
    /// Mean.
    pub mean: f64,
}

impl HopLatency {
    /// Adds one sample.
    pub(crate) fn record_us(&mut self, us: u64) {
        self.histogram.saturating_record(us.clamp(1, MAX_US));
    }

    /// Adds every sample of `other`.
    pub(crate) fn merge(&mut self, other: &HopLatency) {
        // Same bounds on both sides, so adding cannot fail.
        let _ = self.histogram.add(&other.histogram);
    }

    /// p50, p99, max and mean in milliseconds.
    pub(crate) fn summary(&self) -> LatencyMs {
        let h = &self.histogram;
        if h.is_empty() {
            return LatencyMs::default();
        }
        let ms = |us: u64| us as f64 / 1000.0;
        LatencyMs {
            count: h.len(),
            p50: ms(h.value_at_quantile(0.5)),
            p99: ms(h.value_at_quantile(0.99)),
            max: ms(h.max()),
            mean: h.mean() / 1000.0,
        }
    }

    /// Counts per bin of `bin_us` microseconds up to the p99.9 (for a plot):
    /// (bin start ms, count).
    pub(crate) fn bins(&self, bins: usize) -> Vec<(f64, u64)> {
        let h = &self.histogram;
        if h.is_empty() || bins == 0 {
            return Vec::new();
        }
        let top_us = h.value_at_quantile(0.999).max(1);
        let bin_us = top_us.div_ceil(bins as u64).max(1);
        let mut out: Vec<(f64, u64)> = (0..bins)
            .map(|i| ((i as u64 * bin_us) as f64 / 1000.0, 0))
            .collect();
        for v in h.iter_recorded() {
            let i = ((v.value_iterated_to() / bin_us) as usize).min(bins - 1);
            out[i].1 += v.count_at_value();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_in_milliseconds() {
        let mut h = HopLatency::default();
        for us in 1..=1000 {
            h.record_us(us);
        }
        let s = h.summary();
        assert_eq!(s.count, 1000);
        assert!((s.p50 - 0.5).abs() < 0.01, "{s:?}");
        assert!((s.p99 - 0.99).abs() < 0.01, "{s:?}");
        assert!((s.max - 1.0).abs() < 0.01, "{s:?}");
        let bins = h.bins(10);
        assert_eq!(bins.iter().map(|b| b.1).sum::<u64>(), 1000);
    }
}

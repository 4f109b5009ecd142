//! `feel model export`'s table: a model's histograms, one row per class,
//! location, channel and bin, with the bin's range and its training count.

use feel_model::ModelFile;
use feel_tables::Table;

/// The table's columns.
pub mod columns {
    /// The class.
    pub const CLASS: &str = "class";
    /// The location.
    pub const LOCATION: &str = "location";
    /// The channel's name.
    pub const CHANNEL: &str = "channel";
    /// The bin, from 0.
    pub const BIN: &str = "bin";
    /// The bin's lower edge.
    pub const BIN_LO: &str = "bin_lo";
    /// The bin's upper edge.
    pub const BIN_HI: &str = "bin_hi";
    /// Training samples in the bin.
    pub const COUNT: &str = "count";
}

use columns as col;

/// Every histogram cell of `model`.
pub fn export_table(model: &ModelFile) -> Table {
    let h = &model.histograms;
    let o = &h.options;
    let (mut class, mut location, mut channel_name, mut bin) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut bin_lo, mut bin_hi, mut count) = (Vec::new(), Vec::new(), Vec::new());
    for (n, name) in model.classes.iter().enumerate() {
        for s in 0..h.locations {
            for (m, &channel) in o.channels.iter().enumerate() {
                for b in 0..o.bins {
                    let (lo, hi) = h.edges[m].bin_range(b);
                    class.push(name.clone());
                    location.push(s as u32);
                    channel_name.push(model.channels[channel].clone());
                    bin.push(b as u32);
                    bin_lo.push(lo);
                    bin_hi.push(hi);
                    count.push(h.count(n, s, m, b));
                }
            }
        }
    }
    let mut table = Table::new();
    table
        .str(col::CLASS, class)
        .u32(col::LOCATION, location)
        .str(col::CHANNEL, channel_name)
        .u32(col::BIN, bin)
        .f64(col::BIN_LO, bin_lo)
        .f64(col::BIN_HI, bin_hi)
        .u32(col::COUNT, count);
    table
}

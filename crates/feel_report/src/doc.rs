//! The report as a list of blocks, written once and rendered twice: as
//! Markdown (`summary.md`, figures linked as PNG) and as one self-contained
//! HTML page (`index.html`, figures inline as SVG, no scripts, no network).

/// One block of the report.
pub enum Block {
    /// A heading, level 1–3.
    Heading(u8, String),
    /// A paragraph of plain text.
    Text(String),
    /// A table: header, rows; numeric-looking cells are right-aligned.
    Table(Vec<String>, Vec<Vec<String>>),
    /// A figure: file stem under `figures/`, caption, the SVG.
    Figure(String, String, String),
    /// A collapsible group (HTML `<details>`; plain in Markdown).
    Details(String, Vec<Block>),
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn md_cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// A heading's anchor: lower case, letters and digits, words joined by `-`
/// (as GitHub's Markdown anchors).
pub fn slug(text: &str) -> String {
    let mut out = String::new();
    for c in text.to_lowercase().chars() {
        if c.is_alphanumeric() {
            out.push(c);
        } else if (c == ' ' || c == '-') && !out.ends_with('-') {
            out.push('-');
        }
    }
    out.trim_matches('-').to_owned()
}

/// The level-2 headings, for a table of contents.
fn sections(blocks: &[Block]) -> Vec<&str> {
    blocks
        .iter()
        .filter_map(|b| match b {
            Block::Heading(2, text) => Some(text.as_str()),
            _ => None,
        })
        .collect()
}

/// Renders as Markdown, with a table of contents after the title.
pub fn markdown(blocks: &[Block]) -> String {
    let mut out = String::new();
    let contents = sections(blocks);
    for (i, block) in blocks.iter().enumerate() {
        markdown_block(block, &mut out);
        if i == 0 && matches!(block, Block::Heading(1, _)) && contents.len() > 1 {
            out.push_str("Contents: ");
            let links: Vec<String> = contents.iter().map(|h| format!("[{h}](#{})", slug(h))).collect();
            out.push_str(&links.join(" · "));
            out.push_str("\n\n");
        }
    }
    out
}

fn markdown_block(block: &Block, out: &mut String) {
    match block {
        Block::Heading(level, text) => {
            out.push_str(&format!("{} {text}\n\n", "#".repeat(usize::from(*level))));
        }
        Block::Text(text) => out.push_str(&format!("{text}\n\n")),
        Block::Table(header, rows) => {
            out.push_str(&format!(
                "| {} |\n",
                header.iter().map(|h| md_cell(h)).collect::<Vec<_>>().join(" | ")
            ));
            let align: Vec<&str> =
                (0..header.len())
                    .map(|c| {
                        if rows.iter().all(|r| r.get(c).is_some_and(|v| numeric(v))) { "---:" } else { "---" }
                    })
                    .collect();
            out.push_str(&format!("| {} |\n", align.join(" | ")));
            for row in rows {
                out.push_str(&format!(
                    "| {} |\n",
                    row.iter().map(|c| md_cell(c)).collect::<Vec<_>>().join(" | ")
                ));
            }
            out.push('\n');
        }
        Block::Figure(stem, caption, _) => {
            out.push_str(&format!(
                "![{stem}](figures/{stem}.png)\n\n*{caption}* ([SVG](figures/{stem}.svg))\n\n"
            ));
        }
        Block::Details(summary, inner) => {
            out.push_str(&format!("**{summary}**\n\n"));
            for b in inner {
                markdown_block(b, out);
            }
        }
    }
}

fn numeric(cell: &str) -> bool {
    let first = cell.trim_start_matches(['−', '-', '≈', '<', '>']).chars().next();
    first.is_some_and(|c| c.is_ascii_digit()) || cell == "—"
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;max-width:1180px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}\
table{border-collapse:collapse;margin:0.5em 0 1.5em;font-size:0.92em}\
th,td{border:1px solid #ccc;padding:0.25em 0.6em}th{background:#f2f2f2}td.n{text-align:right;font-variant-numeric:tabular-nums}\
figure{margin:1.5em 0}figure svg{max-width:100%;height:auto;border:1px solid #eee}figcaption{font-size:0.92em;color:#444}\
pre{background:#f7f7f7;padding:0.8em;overflow-x:auto;font-size:0.85em}div.table{overflow-x:auto;max-width:100%}details{margin:1em 0}summary{cursor:pointer;font-weight:bold}";

fn html_blocks(blocks: &[Block], out: &mut String) {
    for block in blocks {
        match block {
            Block::Heading(level, text) => {
                out.push_str(&format!("<h{level} id=\"{}\">{}</h{level}>\n", slug(text), escape(text)));
            }
            Block::Text(text) => out.push_str(&format!("<p>{}</p>\n", escape(text))),
            Block::Table(header, rows) => {
                // A wide table scrolls in its own box, not the page.
                out.push_str("<div class=\"table\"><table>\n<tr>");
                for h in header {
                    out.push_str(&format!("<th>{}</th>", escape(h)));
                }
                out.push_str("</tr>\n");
                for row in rows {
                    out.push_str("<tr>");
                    for cell in row {
                        let class = if numeric(cell) { " class=\"n\"" } else { "" };
                        out.push_str(&format!("<td{class}>{}</td>", escape(cell)));
                    }
                    out.push_str("</tr>\n");
                }
                out.push_str("</table></div>\n");
            }
            Block::Figure(stem, caption, svg) => {
                // The SVG inline (its XML declaration, if any, dropped), so the page stands alone.
                let body = svg.find("<svg").and_then(|i| svg.get(i..)).unwrap_or(svg.as_str());
                out.push_str(&format!(
                    "<figure id=\"{stem}\">\n{body}\n<figcaption>{} (<a href=\"figures/{stem}.svg\">SVG</a>, <a href=\"figures/{stem}.png\">PNG</a>)</figcaption>\n</figure>\n",
                    escape(caption)
                ));
            }
            Block::Details(summary, inner) => {
                out.push_str(&format!("<details><summary>{}</summary>\n", escape(summary)));
                html_blocks(inner, out);
                out.push_str("</details>\n");
            }
        }
    }
}

/// Renders as one HTML page.
pub fn html(title: &str, blocks: &[Block]) -> String {
    let mut out = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        escape(title)
    );
    let contents = sections(blocks);
    match blocks.split_first() {
        Some((first @ Block::Heading(1, _), rest)) if contents.len() > 1 => {
            html_blocks(std::slice::from_ref(first), &mut out);
            out.push_str("<nav><b>Contents</b><ul>");
            for h in contents {
                out.push_str(&format!("<li><a href=\"#{}\">{}</a></li>", slug(h), escape(h)));
            }
            out.push_str("</ul></nav>\n");
            html_blocks(rest, &mut out);
        }
        _ => html_blocks(blocks, &mut out),
    }
    out.push_str("</body>\n</html>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_render_in_both_forms() {
        let blocks = vec![
            Block::Heading(2, "R & D".into()),
            Block::Table(vec!["policy".into(), "error %".into()], vec![vec!["a|b".into(), "1.5".into()]]),
        ];
        let md = markdown(&blocks);
        assert_eq!(md, "## R & D\n\n| policy | error % |\n| --- | ---: |\n| a\\|b | 1.5 |\n\n");
        let page = html("t", &blocks);
        assert!(page.contains("<h2 id=\"r-d\">R &amp; D</h2>"));
        assert!(page.contains("<td>a|b</td><td class=\"n\">1.5</td>"));
        assert!(!page.contains("<script"));
    }
}

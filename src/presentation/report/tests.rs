//! The page rendered from the study: its sections in order, one section per figure entry, and
//! every internal link landing on an element of the page.

use super::*;
use crate::study::paper::test_study::study;
use crate::study::paper::{figures, FIGURES};

/// The page, with tiny stand-ins for the rendered figures (the layout does not look inside).
fn page() -> String {
    let st = study();
    let figs: Vec<Rendered> = figures(st)
        .unwrap()
        .into_iter()
        .map(|(stem, fig)| Rendered {
            stem,
            title: fig.title,
            svg:
                "<?xml version=\"1.0\"?>\n<svg width=\"1\" height=\"1\" viewBox=\"0 0 1 1\"></svg>"
                    .into(),
            png: Vec::new(),
        })
        .chain(std::iter::once(Rendered {
            stem: COMPARE_STEM,
            title: "the laws compared".into(),
            svg: "<svg viewBox=\"0 0 1 1\"></svg>".into(),
            png: Vec::new(),
        }))
        .collect();
    paper_report(st, &figs).unwrap()
}

/// The values of `attr="..."` in the page.
fn attributes<'a>(html: &'a str, attr: &str) -> Vec<&'a str> {
    let key = format!(" {attr}=\"");
    html.match_indices(&key)
        .filter_map(|(i, _)| {
            let rest = &html[i + key.len()..];
            rest.find('"').map(|j| &rest[..j])
        })
        .collect()
}

#[test]
fn every_internal_link_lands_on_exactly_one_element() {
    let html = page();
    let ids = attributes(&html, "id");
    let links: Vec<&str> = attributes(&html, "href")
        .into_iter()
        .filter_map(|h| h.strip_prefix('#'))
        .collect();
    assert!(
        links.iter().any(|l| l.starts_with("note-")),
        "no note links"
    );
    for link in links {
        let n = ids.iter().filter(|id| **id == link).count();
        // A study figure's id is both on its heading and on its <figure> (the link lands on
        // the heading, the first); every other target is unique.
        let allowed = if FIGURES.iter().any(|e| e.stem == link && e.paper.is_none()) {
            2
        } else {
            1
        };
        assert_eq!(n, allowed, "#{link}: {n} elements");
    }
}

#[test]
fn every_reading_note_has_its_anchor_in_the_notes_section() {
    let html = page();
    let notes = html
        .find("<h2>Reading notes that change how the paper reads</h2>")
        .unwrap();
    let files = html.find("<h2>Files and reproduction</h2>").unwrap();
    // docs/paper-notes.md has notes 1-11: each is in the section, or is named there with an
    // anchor (7 and 10 have sections of their own, 9 is the table of choices).
    for n in 1..=11 {
        let anchor = format!("id=\"note-{n}\"");
        assert_eq!(html.matches(&anchor).count(), 1, "note {n}");
        let at = html.find(&anchor).unwrap();
        assert!(notes < at && at < files, "note {n} outside its section");
    }
    // A note that is a figure's section links back to it.
    for e in FIGURES {
        if let Some(n) = e.note {
            assert!(
                html.contains(&format!("<a id=\"note-{n}\" href=\"#{}\">", e.stem)),
                "note {n}"
            );
        }
    }
}

#[test]
fn sections_come_in_reading_order_with_one_section_per_figure() {
    let html = page();
    let mut last = 0;
    for h in [
        "<h2>Summary</h2>",
        "<h2>Parameters</h2>",
        "<h2>Model</h2>",
        "<h2>Design</h2>",
        "<h2>Figures 2-6</h2>",
        "<h2>Where a claim depends on a choice</h2>",
        "<h2>Reading notes that change how the paper reads</h2>",
        "<h2>Files and reproduction</h2>",
    ] {
        assert_eq!(html.matches(h).count(), 1, "{h}");
        let at = html.find(h).unwrap();
        assert!(at > last, "{h} out of order");
        last = at;
    }
    let st = study();
    let mut last = 0;
    for e in FIGURES {
        let figure = format!("<figure id=\"{}\">", e.stem);
        assert_eq!(html.matches(&figure).count(), 1, "{}", e.stem);
        let at = html.find(&figure).unwrap();
        assert!(at > last, "{} out of table order", e.stem);
        last = at;
        let v = st.verdict(e.stem).unwrap();
        assert!(
            html.contains(&escape(&crate::format::prettify(&v.sentence))),
            "{}: verdict",
            e.stem
        );
        // Once: not in the summary list, nor in the figure drawn on the page (whose files
        // end their caption with it), whether written with pretty numbers or plain ones.
        // A figure's caption is wrapped into lines, so its first words are looked for.
        for sentence in [crate::format::prettify(&v.sentence), v.sentence.clone()] {
            let start: Vec<&str> = sentence.split_whitespace().take(6).collect();
            let n = html.matches(&escape(&start.join(" "))).count();
            assert!(n <= 1, "{}: the verdict is printed {n} times", e.stem);
        }
        if let Some(p) = e.paper {
            let claim = escape(&format!("Paper's claim: “{}”", p.claim));
            assert_eq!(html.matches(&claim).count(), 1, "{}", e.stem);
        }
    }
    // One summary line per verdict, linking to its figure.
    for v in &st.verdicts {
        assert!(html.contains(&format!("<li><a href=\"#{}\">", v.figure)));
    }
}

//! Parse instructions from stdin, one a line, and print each graph compactly (for eyeballing).
use std::io::BufRead;

fn main() {
    for line in std::io::stdin().lock().lines().map_while(Result::ok) {
        match nlslam_language::parse(&line) {
            Ok(out) => {
                let g = &out.graph;
                let lms: Vec<String> = g
                    .landmarks
                    .iter()
                    .map(|l| {
                        format!(
                            "{}={}{:?}{}",
                            l.id,
                            l.category,
                            l.attributes,
                            l.ordinal.map(|o| format!("#{o}")).unwrap_or_default()
                        )
                    })
                    .collect();
                let tr: Vec<String> = g
                    .transitions
                    .iter()
                    .map(|t| format!("{}>{}:{}", t.from, t.to, t.action))
                    .collect();
                let rel: Vec<String> = g
                    .relations
                    .iter()
                    .map(|r| {
                        format!(
                            "{}-{}:{}{}",
                            r.waypoint,
                            r.landmark,
                            r.relation,
                            r.other
                                .as_deref()
                                .map(|o| format!("+{o}"))
                                .unwrap_or_default()
                        )
                    })
                    .collect();
                println!(
                    "{line}\n  L {}\n  T {}\n  R {}\n  W {:?}",
                    lms.join(" "),
                    tr.join(" "),
                    rel.join(" "),
                    out.warnings
                );
            }
            Err(e) => println!("{line}\n  ERROR {e}"),
        }
    }
}

//! What a Slurm partition's nodes offer, from `sinfo`, and a farm run's
//! request fitted to it (docs/farm.md): jobs asking more CPUs, memory or
//! time than any node of the partition offers are queued by Slurm and
//! never start (`Reason=PartitionConfig`), so `dofray farm` fits its
//! default CPU count and refuses what it cannot fit, before submitting.
//!
//! [`parse_sinfo`] and [`fit`] are pure (fed `sinfo` output as text);
//! [`query`] runs `sinfo`.

/// The `sinfo` arguments [`parse_sinfo`] reads: one line per node and
/// partition (`-N`), hidden partitions too (`-a`), fields
/// `PARTITION|NODE|CPUS|MEMORY_MB|TIMELIMIT`, the default partition
/// marked with a trailing `*`.
pub const SINFO_ARGS: [&str; 4] = ["-h", "-a", "-N", "-o%P|%N|%c|%m|%l"];

/// A count or size sinfo reports: `value`, or at least `value` when sinfo
/// prints `value+` (nodes that differ, aggregated).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Amount {
    pub value: u64,
    /// The true figure may be larger (`2+`): nothing is refused on it.
    pub at_least: bool,
}

/// A Slurm time limit, seconds, or none (`infinite`, `UNLIMITED`, `0`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeLimit {
    Seconds(u64),
    Infinite,
}

/// One node of a partition.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Node {
    pub name: String,
    /// CPUs of the node; `None` when sinfo does not say (`(null)`, `N/A`).
    pub cpus: Option<Amount>,
    /// Memory of the node, MiB (Slurm's MB are 2^20 bytes); `None` when
    /// sinfo does not say.
    pub mem_mib: Option<Amount>,
}

/// A partition and its nodes, as sinfo lists them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Partition {
    pub name: String,
    /// Whether it is the cluster's default partition (`*`).
    pub default: bool,
    pub nodes: Vec<Node>,
    /// Its time limit per job; `None` when sinfo does not say.
    pub time: Option<TimeLimit>,
    /// The time limit as sinfo printed it (for messages).
    pub time_text: String,
}

/// Parses a Slurm time: `MINUTES`, `MM:SS`, `HH:MM:SS`, `D-HH`,
/// `D-HH:MM`, `D-HH:MM:SS`, or `infinite` / `UNLIMITED` / `0` (no
/// limit); `None` when it is none of them.
pub fn parse_time(s: &str) -> Option<TimeLimit> {
    let s = s.trim();
    if ["infinite", "unlimited"].contains(&s.to_ascii_lowercase().as_str()) {
        return Some(TimeLimit::Infinite);
    }
    let num = |t: &str| -> Option<u64> {
        (!t.is_empty() && t.bytes().all(|b| b.is_ascii_digit()))
            .then(|| t.parse().ok())
            .flatten()
    };
    let (days, rest) = match s.split_once('-') {
        Some((d, r)) => (Some(num(d)?), r),
        None => (None, s),
    };
    let p: Vec<u64> = rest.split(':').map(num).collect::<Option<_>>()?;
    let secs = match (days, p.as_slice()) {
        (None, [m]) => m * 60,
        (None, [m, s]) => m * 60 + s,
        (None, [h, m, s]) | (Some(_), [h, m, s]) => h * 3600 + m * 60 + s,
        (Some(_), [h]) => h * 3600,
        (Some(_), [h, m]) => h * 3600 + m * 60,
        _ => return None,
    } + days.unwrap_or(0) * 86_400;
    Some(if secs == 0 {
        TimeLimit::Infinite
    } else {
        TimeLimit::Seconds(secs)
    })
}

/// Parses a count (`2`, `2+`); `None` for what sinfo prints when it does
/// not know (`(null)`, `N/A`, `n/a`, empty) or anything else.
fn parse_count(s: &str) -> Option<Amount> {
    let s = s.trim();
    let (v, at_least) = match s.strip_suffix('+') {
        Some(v) => (v, true),
        None => (s, false),
    };
    Some(Amount {
        value: v.parse().ok()?,
        at_least,
    })
}

/// Parses a memory size in MiB: sinfo's `%m` (MB, a plain number, `N+`),
/// or with a unit suffix `K`, `M`, `G`, `T` (KiB rounded down).
fn parse_mem_mib(s: &str) -> Option<Amount> {
    let s = s.trim();
    let (body, plus) = match s.strip_suffix('+') {
        Some(b) => (b, "+"),
        None => (s, ""),
    };
    let (digits, shift) = match body.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let shift: i32 = match c.to_ascii_uppercase() {
                'K' => -10,
                'M' => 0,
                'G' => 10,
                'T' => 20,
                _ => return None,
            };
            (&body[..i], shift)
        }
        _ => (body, 0),
    };
    let a = parse_count(&format!("{digits}{plus}"))?;
    let value = if shift < 0 {
        a.value >> -shift
    } else {
        a.value.checked_mul(1 << shift)?
    };
    Some(Amount { value, ..a })
}

/// The partition `wanted` (the default one, marked `*`, when `None`) from
/// `sinfo` output in the [`SINFO_ARGS`] format. Lines that are not five
/// fields are skipped. An error (a sentence) when the partition is not
/// listed, or no partition is the default.
pub fn parse_sinfo(text: &str, wanted: Option<&str>) -> Result<Partition, String> {
    let mut parts: Vec<Partition> = Vec::new();
    for line in text.lines() {
        let f: Vec<&str> = line.trim().split('|').collect();
        let [part, node, cpus, mem, time] = f.as_slice() else {
            continue;
        };
        let (name, default) = match part.strip_suffix('*') {
            Some(n) => (n, true),
            None => (*part, false),
        };
        let i = match parts.iter().position(|p| p.name == name) {
            Some(i) => i,
            None => {
                parts.push(Partition {
                    name: name.to_string(),
                    default,
                    nodes: Vec::new(),
                    time: parse_time(time),
                    time_text: time.trim().to_string(),
                });
                parts.len() - 1
            }
        };
        parts[i].nodes.push(Node {
            name: node.trim().to_string(),
            cpus: parse_count(cpus),
            mem_mib: parse_mem_mib(mem),
        });
    }
    let names = || {
        let n: Vec<&str> = parts.iter().map(|p| p.name.as_str()).collect();
        if n.is_empty() {
            "none".to_string()
        } else {
            n.join(", ")
        }
    };
    let found = match wanted {
        Some(w) => parts.iter().position(|p| p.name == w).ok_or_else(|| {
            format!(
                "partition '{w}' is not one of the cluster's (sinfo lists: {})",
                names()
            )
        })?,
        None => parts.iter().position(|p| p.default).ok_or_else(|| {
            format!(
                "the cluster has no default partition (sinfo lists: {}); give --partition",
                names()
            )
        })?,
    };
    Ok(parts.swap_remove(found))
}

/// What the jobs of a farm run ask of one node.
#[derive(Clone, Debug)]
pub struct Ask {
    /// `--cpus`, when given; `None` = [`super::DEFAULT_CPUS`], fitted.
    pub cpus: Option<u32>,
    /// Memory of a render task, MiB, and whether `--mem` gave it (else
    /// the estimate).
    pub mem_mib: u64,
    pub mem_given: bool,
    /// Memory of a merge job, MiB.
    pub merge_mem_mib: u64,
    /// `--time`, as given and parsed.
    pub time: Option<(String, TimeLimit)>,
}

/// The request fitted to a partition: the CPU count to use, notes to
/// print (the fitting), and problems (each a reason the jobs could never
/// start); problems mean refusing to submit.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Fit {
    pub cpus: u32,
    pub notes: Vec<String>,
    pub problems: Vec<String>,
}

/// The largest figure of `nodes` by `get`; `None` when some node's is
/// unknown or a lower bound (then nothing can be refused on it).
fn largest(nodes: &[Node], get: impl Fn(&Node) -> Option<Amount>) -> Option<u64> {
    let all: Option<Vec<Amount>> = nodes.iter().map(get).collect();
    let all = all.filter(|a| !a.is_empty() && a.iter().all(|x| !x.at_least))?;
    all.iter().map(|a| a.value).max()
}

/// Whether some node of `nodes` has `cpus` CPUs and `mem` MiB (an unknown
/// figure counts as enough).
fn some_node_has(nodes: &[Node], cpus: u64, mem: u64) -> bool {
    let enough = |a: Option<Amount>, want: u64| a.is_none_or(|a| a.at_least || a.value >= want);
    nodes
        .iter()
        .any(|n| enough(n.cpus, cpus) && enough(n.mem_mib, mem))
}

/// Fits `ask` to partition `p`: the default CPU count is lowered to the
/// most CPUs a node has (a note says so); an explicit `--cpus`, a task's
/// or merge's memory, or `--time` beyond what any node (or the partition's
/// time limit) offers is a problem naming the value and the limit.
pub fn fit(p: &Partition, ask: &Ask) -> Fit {
    let mut f = Fit {
        cpus: ask.cpus.unwrap_or(super::DEFAULT_CPUS),
        ..Fit::default()
    };
    let part = format!("partition '{}'", p.name);
    fit_cpus(p, ask, &part, &mut f);
    fit_mem(p, ask, &part, &mut f);
    if f.problems.is_empty() && !some_node_has(&p.nodes, f.cpus.into(), ask.mem_mib) {
        f.problems.push(format!(
            "no node of {part} has both {} CPUs and {} MiB",
            f.cpus, ask.mem_mib
        ));
    }
    fit_time(p, ask, &part, &mut f);
    f
}

/// The CPUs of [`fit`]: the default lowered, an explicit count checked.
fn fit_cpus(p: &Partition, ask: &Ask, part: &str, f: &mut Fit) {
    match (ask.cpus, largest(&p.nodes, |n| n.cpus)) {
        (None, Some(m)) if m < u64::from(f.cpus) && m > 0 => {
            f.notes.push(format!(
                "--cpus: {m} per task, the most a node of {part} has (sinfo), not the default {}",
                f.cpus
            ));
            f.cpus = m as u32;
        }
        (Some(c), Some(m)) if u64::from(c) > m => f.problems.push(format!(
            "--cpus {c}: the largest node of {part} has {m} CPUs"
        )),
        _ => {}
    }
}

/// The memory of [`fit`]: a task's (given or estimated) and a merge's.
fn fit_mem(p: &Partition, ask: &Ask, part: &str, f: &mut Fit) {
    let Some(m) = largest(&p.nodes, |n| n.mem_mib) else {
        return;
    };
    if ask.mem_mib > m {
        let what = if ask.mem_given {
            format!("--mem {} MiB", ask.mem_mib)
        } else {
            format!(
                "the estimated memory per task, {} MiB (set --mem MIB to ask less),",
                ask.mem_mib
            )
        };
        f.problems.push(format!(
            "{what} is more than the largest node of {part} has, {m} MiB"
        ));
    }
    if ask.merge_mem_mib > m {
        f.problems.push(format!(
            "a merge job needs {} MiB, more than the largest node of {part} has, {m} MiB",
            ask.merge_mem_mib
        ));
    }
}

/// The `--time` of [`fit`] against the partition's time limit.
fn fit_time(p: &Partition, ask: &Ask, part: &str, f: &mut Fit) {
    let (Some((text, asked)), Some(limit)) = (&ask.time, p.time) else {
        return;
    };
    let over = match (*asked, limit) {
        (_, TimeLimit::Infinite) => false,
        (TimeLimit::Infinite, TimeLimit::Seconds(_)) => true,
        (TimeLimit::Seconds(t), TimeLimit::Seconds(l)) => t > l,
    };
    if over {
        f.problems.push(format!(
            "--time {text}: the time limit of {part} is {}",
            p.time_text
        ));
    }
}

/// One line on what partition `p` offers (the largest node, the time
/// limit), for `--dry-run`'s report.
pub fn summary(p: &Partition) -> String {
    let show = |v: Option<u64>, unit: &str| match v {
        Some(v) => format!("{v} {unit}"),
        None => format!("? {unit}"),
    };
    format!(
        "slurm: partition '{}'{}: {} node(s), the largest {} and {}, time limit {}",
        p.name,
        if p.default { " (default)" } else { "" },
        p.nodes.len(),
        show(largest(&p.nodes, |n| n.cpus), "CPUs"),
        show(largest(&p.nodes, |n| n.mem_mib), "MiB"),
        p.time_text
    )
}

/// What running `sinfo` gave.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Sinfo {
    /// No `sinfo` on the PATH (not a Slurm machine).
    Missing,
    /// `sinfo` ran and failed (its message), or could not be started.
    Failed(String),
    /// Its standard output.
    Output(String),
}

/// Runs `sinfo` with [`SINFO_ARGS`].
pub fn query() -> Sinfo {
    match std::process::Command::new("sinfo")
        .args(SINFO_ARGS)
        .output()
    {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Sinfo::Missing,
        Err(e) => Sinfo::Failed(e.to_string()),
        Ok(o) if !o.status.success() => Sinfo::Failed(format!(
            "{}: {}",
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        )),
        Ok(o) => Sinfo::Output(String::from_utf8_lossy(&o.stdout).into_owned()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn amount(value: u64, at_least: bool) -> Option<Amount> {
        Some(Amount { value, at_least })
    }

    #[test]
    fn slurm_times_parse_in_every_format() {
        let s = |v| Some(TimeLimit::Seconds(v));
        assert_eq!(parse_time("90"), s(90 * 60));
        assert_eq!(parse_time("30:15"), s(30 * 60 + 15));
        assert_eq!(parse_time("02:00:00"), s(7200));
        assert_eq!(parse_time("1-00:00:00"), s(86_400));
        assert_eq!(parse_time("2-12"), s(2 * 86_400 + 12 * 3600));
        assert_eq!(parse_time("1-02:30"), s(86_400 + 2 * 3600 + 30 * 60));
        assert_eq!(parse_time(" 7-00:00:01 "), s(7 * 86_400 + 1));
        for inf in ["infinite", "UNLIMITED", "INFINITE", "0", "00:00:00"] {
            assert_eq!(parse_time(inf), Some(TimeLimit::Infinite), "{inf}");
        }
        for bad in [
            "",
            "(null)",
            "n/a",
            "1:2:3:4",
            "1-",
            "-5",
            "1h",
            "1-2:3:4:5",
            "a:b",
        ] {
            assert_eq!(parse_time(bad), None, "{bad}");
        }
    }

    #[test]
    fn counts_and_memory_parse_with_lower_bounds_and_suffixes() {
        assert_eq!(parse_count("2"), amount(2, false));
        assert_eq!(parse_count("2+"), amount(2, true));
        for unknown in ["(null)", "N/A", "n/a", "", "+", "x2"] {
            assert_eq!(parse_count(unknown), None, "{unknown}");
            assert_eq!(parse_mem_mib(unknown), None, "{unknown}");
        }
        assert_eq!(parse_mem_mib("21692"), amount(21692, false));
        assert_eq!(parse_mem_mib("1800+"), amount(1800, true));
        assert_eq!(parse_mem_mib("512M"), amount(512, false));
        assert_eq!(parse_mem_mib("4G"), amount(4096, false));
        assert_eq!(parse_mem_mib("2g+"), amount(2048, true));
        assert_eq!(parse_mem_mib("1T"), amount(1 << 20, false));
        assert_eq!(parse_mem_mib("2048K"), amount(2, false));
        assert_eq!(parse_mem_mib("5X"), None);
    }

    /// Two partitions, the default `ci` with two unlike nodes, `big` with
    /// a node whose memory sinfo does not know.
    const TWO: &str = "ci*|n1|2|1800|1-00:00:00\n\
                       ci*|n2|4|900|1-00:00:00\n\
                       big|b1|64|(null)|infinite\n\
                       garbage line\n";

    #[test]
    fn sinfo_output_gives_the_default_or_the_named_partition() {
        let ci = parse_sinfo(TWO, None).unwrap();
        assert_eq!((ci.name.as_str(), ci.default), ("ci", true));
        assert_eq!(ci.nodes.len(), 2);
        assert_eq!(ci.nodes[1].cpus, amount(4, false));
        assert_eq!(ci.nodes[1].mem_mib, amount(900, false));
        assert_eq!(ci.time, Some(TimeLimit::Seconds(86_400)));
        let big = parse_sinfo(TWO, Some("big")).unwrap();
        assert_eq!((big.default, big.time), (false, Some(TimeLimit::Infinite)));
        assert_eq!(big.nodes[0].mem_mib, None);
        assert_eq!(
            summary(&big),
            "slurm: partition 'big': 1 node(s), the largest 64 CPUs and ? MiB, time limit infinite"
        );
        let e = parse_sinfo(TWO, Some("gpu")).unwrap_err();
        assert!(
            e.contains("'gpu'") && e.contains("sinfo lists: ci, big"),
            "{e}"
        );
        let e = parse_sinfo("big|b1|64|100|(null)\n", None).unwrap_err();
        assert!(
            e.contains("no default partition") && e.contains("--partition"),
            "{e}"
        );
        let e = parse_sinfo("", Some("ci")).unwrap_err();
        assert!(e.contains("sinfo lists: none"), "{e}");
        // An unknown time limit checks no --time.
        assert_eq!(parse_sinfo("p*|n|2|100|(null)", None).unwrap().time, None);
    }

    fn ask(cpus: Option<u32>, mem_mib: u64, time: Option<&str>) -> Ask {
        Ask {
            cpus,
            mem_mib,
            mem_given: false,
            merge_mem_mib: 200,
            time: time.map(|t| (t.to_string(), parse_time(t).unwrap())),
        }
    }

    #[test]
    fn the_default_cpus_are_fitted_to_the_largest_node_and_said() {
        let one = parse_sinfo("ci*|vm|2|21692|infinite\n", None).unwrap();
        let f = fit(&one, &ask(None, 100, None));
        assert_eq!(f.cpus, 2);
        assert!(f.problems.is_empty(), "{:?}", f.problems);
        assert_eq!(f.notes.len(), 1);
        assert!(
            f.notes[0].contains("2 per task") && f.notes[0].contains("partition 'ci'"),
            "{:?}",
            f.notes
        );
        // A node of 4 or more: the default stays, no note.
        let ci = parse_sinfo(TWO, None).unwrap();
        let f = fit(&ci, &ask(None, 100, Some("02:00:00")));
        assert_eq!((f.cpus, f.notes.len(), f.problems.len()), (4, 0, 0));
        // A lower bound (2+) or an unknown count: left as asked.
        for c in ["2+", "(null)"] {
            let p = parse_sinfo(&format!("ci*|vm|{c}|1000|infinite"), None).unwrap();
            let f = fit(&p, &ask(Some(64), 50, None));
            assert_eq!((f.cpus, f.notes.len(), f.problems.len()), (64, 0, 0), "{c}");
        }
    }

    #[test]
    fn what_no_node_offers_is_a_problem_naming_the_value_and_the_limit() {
        let ci = parse_sinfo(TWO, None).unwrap();
        let f = fit(&ci, &ask(Some(64), 100, None));
        assert_eq!(
            f.problems,
            ["--cpus 64: the largest node of partition 'ci' has 4 CPUs"]
        );
        let mut a = ask(Some(2), 4000, Some("3-00:00:00"));
        a.mem_given = true;
        let f = fit(&ci, &a);
        assert_eq!(
            f.problems,
            [
                "--mem 4000 MiB is more than the largest node of partition 'ci' has, 1800 MiB",
                "--time 3-00:00:00: the time limit of partition 'ci' is 1-00:00:00",
            ]
        );
        let f = fit(&ci, &ask(Some(2), 4000, Some("UNLIMITED")));
        assert!(f.problems[0].contains("estimated memory per task, 4000 MiB (set --mem"));
        assert!(
            f.problems[1].contains("--time UNLIMITED"),
            "{:?}",
            f.problems
        );
        let mut a = ask(Some(1), 100, None);
        a.merge_mem_mib = 5000;
        let f = fit(&ci, &a);
        assert!(
            f.problems[0].contains("a merge job needs 5000 MiB"),
            "{:?}",
            f
        );
        // 4 CPUs on n2, 1800 MiB on n1: each fits, but not on one node.
        let f = fit(&ci, &ask(Some(4), 1000, None));
        assert_eq!(
            f.problems,
            ["no node of partition 'ci' has both 4 CPUs and 1000 MiB"]
        );
        // Unknown memory, infinite time: nothing to refuse.
        let big = parse_sinfo(TWO, Some("big")).unwrap();
        let f = fit(&big, &ask(Some(64), 1 << 30, Some("30-00:00:00")));
        assert!(f.problems.is_empty(), "{:?}", f.problems);
    }
}

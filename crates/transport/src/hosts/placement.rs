//! Which drone flies on which host: few graph edges cut, each host given exactly its
//! capacity, deterministic and near-linear in the number of edges.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BTreeSet, VecDeque};

use super::{HostsError, HostsFile, MAX_HOSTS, Result};

/// Most improvement passes of [`Placement::new`]; each pass only ever lowers the cut, and
/// the loop stops earlier at the first pass that finds no improving swap.
const MAX_PASSES: usize = 16;
/// The host of a drone not placed yet (hosts are < [`MAX_HOSTS`]).
const UNPLACED: u16 = u16::MAX;

/// Which host each drone flies on.
///
/// Built by [`Placement::new`] (or [`Placement::for_hosts`] from a hosts file) so that
/// few graph edges join drones on different hosts, or given explicitly with
/// [`Placement::from_hosts`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Placement {
    /// The host of each drone, by drone id; each < `hosts`.
    host_of: Vec<u16>,
    /// The number of hosts, 1..=[`MAX_HOSTS`].
    hosts: usize,
}

impl Placement {
    /// Drones to hosts, keeping graph neighbours together. `neighbours[i]` lists the
    /// neighbours of drone i, sorted ascending without repeats, of an undirected graph
    /// (j in `neighbours[i]` ⇔ i in `neighbours[j]`, no self-loops). `capacity[h]` is how
    /// many drones host h takes (0 is allowed); the capacities must sum to
    /// N = `neighbours.len()`, and there must be 1..=[`MAX_HOSTS`] of them.
    ///
    /// Host h gets exactly `capacity[h]` drones. Two starts are each improved, and the
    /// one with fewer cut edges is kept (the first on a tie):
    ///
    /// 1. *Growth*: host 0, then host 1, … is filled to its capacity by a breadth-first
    ///    search that starts (and, when a connected component runs out, restarts) at the
    ///    unplaced drone with the fewest unplaced neighbours, lowest id first — a drone
    ///    on the edge of what is left, so the rest stays in one piece.
    /// 2. *Id order*: drones `0..capacity[0]` on host 0, the next `capacity[1]` on host
    ///    1, …; kept because shows usually number drones along their formation, where it
    ///    is already good. It also bounds the result: never more cut edges than id order.
    ///
    /// *Improvement*, at most 16 passes: for each pair of hosts (a, b) joined by a cut
    /// edge, the drones of a with a neighbour on b and those of b with a neighbour on a,
    /// each sorted by the gain of moving to the other host; pairs (i on a, j on b) are
    /// swapped greedily, best gain first, while `gain(i→b) + gain(j→a) − 2·[i~j] > 0`.
    /// A swapped drone and its neighbours sit out the rest of the round (their gains
    /// changed), so every swap lowers the cut by exactly its gain. Each pass costs O(E log E).
    pub fn new(neighbours: &[Vec<usize>], capacity: &[usize]) -> Result<Placement> {
        check_host_count(capacity.len())?;
        let n = neighbours.len();
        let sum = capacity
            .iter()
            .try_fold(0usize, |sum, &c| sum.checked_add(c))
            .unwrap_or(usize::MAX);
        if sum != n {
            return Err(HostsError::CapacitySum { sum, n });
        }
        check_graph(neighbours)?;
        let hosts = capacity.len();
        let (grown, _) = improve(neighbours, hosts, grow(neighbours, capacity));
        let (in_order, _) = improve(neighbours, hosts, id_order(capacity));
        let host_of = if cut_of(&in_order, neighbours) < cut_of(&grown, neighbours) {
            in_order
        } else {
            grown
        };
        Ok(Placement { host_of, hosts })
    }

    /// Capacities when none are given: `n` split as evenly as possible, the remainder
    /// going one each to the first hosts (n = 16, 3 hosts: `[6, 5, 5]`). Empty for 0
    /// hosts.
    pub fn even_capacity(n: usize, hosts: usize) -> Vec<usize> {
        if hosts == 0 {
            return Vec::new();
        }
        let (each, extra) = (n / hosts, n % hosts);
        (0..hosts).map(|h| each + usize::from(h < extra)).collect()
    }

    /// The placement of a hosts file's run: each host's `drones` if every host gives it
    /// (they must sum to N = `neighbours.len()`), [`Placement::even_capacity`] if none
    /// does; then [`Placement::new`]. Refuses `drones` given on some hosts only, naming
    /// the first host without it.
    pub fn for_hosts(file: &HostsFile, neighbours: &[Vec<usize>]) -> Result<Placement> {
        let n = neighbours.len();
        let given = file.hosts.iter().position(|h| h.drones.is_some());
        let capacity = match given {
            None => Self::even_capacity(n, file.hosts.len()),
            Some(given_index) => {
                let mut capacity = Vec::with_capacity(file.hosts.len());
                for (index, host) in file.hosts.iter().enumerate() {
                    let Some(drones) = host.drones else {
                        return Err(HostsError::DronesMissing {
                            index,
                            name: host.name.clone(),
                            given_index,
                            given_name: file.hosts[given_index].name.clone(),
                        });
                    };
                    capacity.push(drones);
                }
                let sum = capacity
                    .iter()
                    .try_fold(0usize, |sum, &c| sum.checked_add(c))
                    .unwrap_or(usize::MAX);
                if sum != n {
                    return Err(HostsError::DronesSum { sum, n });
                }
                capacity
            }
        };
        Self::new(neighbours, &capacity)
    }

    /// An explicit assignment: drone i flies on host `host_of[i]`, which must be below
    /// `hosts` (1..=[`MAX_HOSTS`]).
    pub fn from_hosts(host_of: Vec<u16>, hosts: usize) -> Result<Placement> {
        check_host_count(hosts)?;
        if let Some((drone, &host)) = host_of
            .iter()
            .enumerate()
            .find(|&(_, &h)| usize::from(h) >= hosts)
        {
            return Err(HostsError::Assignment {
                drone,
                host: usize::from(host),
                hosts,
            });
        }
        Ok(Placement { host_of, hosts })
    }

    /// The host drone `drone` flies on.
    ///
    /// # Panics
    ///
    /// If `drone` ≥ [`Placement::n`], like slice indexing.
    pub fn host_of(&self, drone: usize) -> usize {
        usize::from(self.host_of[drone])
    }

    /// The number of hosts.
    pub fn hosts(&self) -> usize {
        self.hosts
    }

    /// The number of drones N.
    pub fn n(&self) -> usize {
        self.host_of.len()
    }

    /// The drones on `host`, ascending (empty for a host that does not exist).
    pub fn drones_on(&self, host: usize) -> Vec<usize> {
        (0..self.n())
            .filter(|&i| usize::from(self.host_of[i]) == host)
            .collect()
    }

    /// The host of each drone, by drone id.
    pub fn as_slice(&self) -> &[u16] {
        &self.host_of
    }

    /// The number of undirected graph edges whose two drones are on different hosts,
    /// each counted once (from its lower-id end; ids beyond N are ignored).
    pub fn cut_edges(&self, neighbours: &[Vec<usize>]) -> usize {
        cut_of(&self.host_of, neighbours)
    }

    /// For each pair of hosts (a, b), a < b, joined by at least one cut edge: `(a, b,
    /// number of cut edges between them)`, sorted by (a, b).
    pub fn cut_between(&self, neighbours: &[Vec<usize>]) -> Vec<(usize, usize, usize)> {
        let mut between: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        for (i, j) in edges(neighbours, self.n()) {
            let (a, b) = (self.host_of(i), self.host_of(j));
            if a != b {
                *between.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        between.into_iter().map(|((a, b), c)| (a, b, c)).collect()
    }

    /// A one-line report, hosts named by `names` (`h<index>` past its end): `2 hosts: a
    /// 8 drones, b 8 drones; 2 of 24 graph edges cut (a–b 2)`.
    pub fn describe(&self, neighbours: &[Vec<usize>], names: &[String]) -> String {
        let name = |h: usize| names.get(h).cloned().unwrap_or_else(|| format!("h{h}"));
        let mut drones = vec![0usize; self.hosts];
        for &h in &self.host_of {
            drones[usize::from(h)] += 1;
        }
        let per_host: Vec<String> = drones
            .iter()
            .enumerate()
            .map(|(h, &d)| format!("{} {}", name(h), plural(d, "drone")))
            .collect();
        let total = edges(neighbours, self.n()).count();
        let between = self.cut_between(neighbours);
        let cut: usize = between.iter().map(|&(_, _, c)| c).sum();
        let mut line = format!(
            "{}: {}; {cut} of {} cut",
            plural(self.hosts, "host"),
            per_host.join(", "),
            plural(total, "graph edge"),
        );
        if !between.is_empty() {
            let pairs: Vec<String> = between
                .iter()
                .map(|&(a, b, c)| format!("{}–{} {c}", name(a), name(b)))
                .collect();
            line.push_str(&format!(" ({})", pairs.join(", ")));
        }
        line
    }
}

/// `count` and `noun`, with an `s` unless the count is 1.
fn plural(count: usize, noun: &str) -> String {
    if count == 1 {
        format!("1 {noun}")
    } else {
        format!("{count} {noun}s")
    }
}

/// 1..=[`MAX_HOSTS`] hosts.
fn check_host_count(count: usize) -> Result<()> {
    if count == 0 || count > MAX_HOSTS {
        Err(HostsError::Hosts { count })
    } else {
        Ok(())
    }
}

/// Every list sorted ascending without repeats, within `0..N`, without the drone itself;
/// then every edge listed from both ends (checked second, so binary search is sound).
fn check_graph(neighbours: &[Vec<usize>]) -> Result<()> {
    let n = neighbours.len();
    for (drone, list) in neighbours.iter().enumerate() {
        let fail = |message: String| Err(HostsError::Graph { drone, message });
        let mut previous: Option<usize> = None;
        for &j in list {
            if j >= n {
                return fail(format!("drone {j} is outside 0..{n}"));
            }
            if j == drone {
                return fail("lists the drone itself".to_string());
            }
            if let Some(p) = previous
                && p >= j
            {
                return fail(format!(
                    "{j} after {p}: must be sorted ascending, without repeats"
                ));
            }
            previous = Some(j);
        }
    }
    for (drone, list) in neighbours.iter().enumerate() {
        if let Some(&j) = list
            .iter()
            .find(|&&j| neighbours[j].binary_search(&drone).is_err())
        {
            return Err(HostsError::Graph {
                drone,
                message: format!(
                    "lists {j}, but drone {j} does not list {drone}; the graph must be undirected"
                ),
            });
        }
    }
    Ok(())
}

/// The undirected edges (i, j), i < j < `n`, from their lower-id end.
fn edges(neighbours: &[Vec<usize>], n: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
    neighbours
        .iter()
        .take(n)
        .enumerate()
        .flat_map(move |(i, list)| {
            list.iter()
                .filter(move |&&j| j > i && j < n)
                .map(move |&j| (i, j))
        })
}

/// The cut edges of an assignment.
fn cut_of(host_of: &[u16], neighbours: &[Vec<usize>]) -> usize {
    edges(neighbours, host_of.len())
        .filter(|&(i, j)| host_of[i] != host_of[j])
        .count()
}

/// Drones `0..capacity[0]` on host 0, the next `capacity[1]` on host 1, and so on.
fn id_order(capacity: &[usize]) -> Vec<u16> {
    let mut host_of = Vec::with_capacity(capacity.iter().sum());
    for (h, &c) in capacity.iter().enumerate() {
        host_of.extend(std::iter::repeat_n(h as u16, c));
    }
    host_of
}

/// The growth start of [`Placement::new`]: each host in turn filled by breadth-first
/// search from the unplaced drone with the fewest unplaced neighbours (lowest id first).
/// The capacities sum to N and the graph is checked.
fn grow(neighbours: &[Vec<usize>], capacity: &[usize]) -> Vec<u16> {
    let n = neighbours.len();
    let mut host_of = vec![UNPLACED; n];
    let mut free_degree: Vec<usize> = neighbours.iter().map(Vec::len).collect();
    // (unplaced neighbours, id) of every unplaced drone: its first entry is the next start.
    let mut unplaced: BTreeSet<(usize, usize)> = (0..n).map(|i| (free_degree[i], i)).collect();
    let mut frontier = VecDeque::new();
    for (h, &take) in capacity.iter().enumerate() {
        // A new host grows from the edge of what is left, not from the last frontier.
        frontier.clear();
        for _ in 0..take {
            let next = std::iter::from_fn(|| frontier.pop_front())
                .find(|&v: &usize| host_of[v] == UNPLACED)
                .or_else(|| unplaced.first().map(|&(_, v)| v));
            let Some(v) = next else {
                debug_assert!(false, "capacities sum to N");
                break;
            };
            host_of[v] = h as u16;
            unplaced.remove(&(free_degree[v], v));
            for &u in &neighbours[v] {
                if host_of[u] == UNPLACED {
                    unplaced.remove(&(free_degree[u], u));
                    free_degree[u] -= 1;
                    unplaced.insert((free_degree[u], u));
                    frontier.push_back(u);
                }
            }
        }
    }
    host_of
}

/// Neighbours of drone `i` on host `here` and on host `there`.
fn links(
    neighbours: &[Vec<usize>],
    host_of: &[u16],
    i: usize,
    here: u16,
    there: u16,
) -> (i64, i64) {
    neighbours[i].iter().fold((0, 0), |(h, t), &j| {
        (
            h + i64::from(host_of[j] == here),
            t + i64::from(host_of[j] == there),
        )
    })
}

/// The improvement of [`Placement::new`]: passes of gain-ordered swaps between the two
/// hosts of each cut edge, until a pass finds none or after [`MAX_PASSES`]. Returns the
/// improved assignment and by how many edges its cut is lower.
fn improve(neighbours: &[Vec<usize>], hosts: usize, mut host_of: Vec<u16>) -> (Vec<u16>, i64) {
    let mut gained = 0;
    if hosts < 2 {
        return (host_of, gained);
    }
    // `touched[i] == round`: drone i or a neighbour was swapped in this round.
    let mut touched = vec![0u32; neighbours.len()];
    let mut round = 0u32;
    let mut ends: Vec<(u16, u16, usize)> = Vec::new();
    for _ in 0..MAX_PASSES {
        // Each end of each cut edge, keyed by the (lower, higher) host pair of the edge.
        ends.clear();
        for (i, list) in neighbours.iter().enumerate() {
            for &j in list {
                let (a, b) = (host_of[i], host_of[j]);
                if a != b {
                    ends.push((a.min(b), a.max(b), i));
                }
            }
        }
        ends.sort_unstable();
        ends.dedup();
        let before = gained;
        for pair in ends.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
            round += 1;
            let (a, b) = (pair[0].0, pair[0].1);
            let drones = pair.iter().map(|&(_, _, i)| i);
            gained += swap_round(
                neighbours,
                &mut host_of,
                (a, b),
                drones,
                &mut touched,
                round,
            );
        }
        if gained == before {
            break;
        }
    }
    (host_of, gained)
}

/// One round of swaps between hosts a and b among `drones` (ends of a–b cut edges at the
/// start of the pass; ones that moved since are skipped). Returns by how many edges the
/// cut is lower.
fn swap_round(
    neighbours: &[Vec<usize>],
    host_of: &mut [u16],
    (a, b): (u16, u16),
    drones: impl Iterator<Item = usize>,
    touched: &mut [u32],
    round: u32,
) -> i64 {
    // (gain of moving to the other host, id) of each drone with a neighbour there.
    let (mut on_a, mut on_b) = (Vec::new(), Vec::new());
    for i in drones {
        let here = host_of[i];
        let (there, side) = match here {
            h if h == a => (b, &mut on_a),
            h if h == b => (a, &mut on_b),
            _ => continue,
        };
        let (inside, across) = links(neighbours, host_of, i, here, there);
        if across > 0 {
            side.push((across - inside, i));
        }
    }
    on_a.sort_unstable_by_key(|&(gain, i)| (Reverse(gain), i));
    on_b.sort_unstable_by_key(|&(gain, i)| (Reverse(gain), i));
    let mut gained = 0;
    let mut first_b = 0;
    for &(gain_i, i) in &on_a {
        if touched[i] == round {
            continue;
        }
        while first_b < on_b.len() && touched[on_b[first_b].1] == round {
            first_b += 1;
        }
        let Some(&(top_b, _)) = on_b.get(first_b) else {
            break;
        };
        // on_a is sorted by gain: no later i can reach a positive swap either.
        if gain_i + top_b <= 0 {
            break;
        }
        let mut best: Option<(i64, usize)> = None;
        for &(gain_j, j) in &on_b[first_b..] {
            if touched[j] == round {
                continue;
            }
            let floor = best.map_or(0, |(g, _)| g);
            if gain_i + gain_j <= floor {
                break;
            }
            // Swapping two neighbours keeps their shared edge cut: it counts in both gains.
            let adjacent = neighbours[i].binary_search(&j).is_ok();
            let gain = gain_i + gain_j - if adjacent { 2 } else { 0 };
            if gain > floor {
                best = Some((gain, j));
            }
            if !adjacent {
                // Later j have no larger gain and at best the same, non-adjacent swap.
                break;
            }
        }
        if let Some((gain, j)) = best {
            host_of[i] = b;
            host_of[j] = a;
            for &k in [i, j].iter().chain(&neighbours[i]).chain(&neighbours[j]) {
                touched[k] = round;
            }
            gained += gain;
        }
    }
    gained
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The undirected graph on `0..n` with `pairs` as edges (self-loops and repeats
    /// dropped), as sorted neighbour lists.
    fn graph(n: usize, pairs: impl IntoIterator<Item = (usize, usize)>) -> Vec<Vec<usize>> {
        let mut lists = vec![Vec::new(); n];
        for (i, j) in pairs {
            if i != j {
                lists[i].push(j);
                lists[j].push(i);
            }
        }
        for list in &mut lists {
            list.sort_unstable();
            list.dedup();
        }
        lists
    }

    fn ring(n: usize) -> Vec<Vec<usize>> {
        graph(n, (0..n).map(|i| (i, (i + 1) % n)))
    }

    fn path(n: usize) -> Vec<Vec<usize>> {
        graph(n, (1..n).map(|i| (i - 1, i)))
    }

    fn complete(n: usize) -> Vec<Vec<usize>> {
        graph(n, (0..n).flat_map(|i| (0..i).map(move |j| (i, j))))
    }

    /// A ring where each drone also links to the 7 next ones beyond its neighbour:
    /// degree 16, the most a drone has ([`swarmshow_core::msg::MAX_NEIGHBOURS`]).
    fn ring_with_chords(n: usize) -> Vec<Vec<usize>> {
        graph(
            n,
            (0..n).flat_map(|i| (1..=8).map(move |k| (i, (i + k) % n))),
        )
    }

    /// A `w` × `h` 4-connected grid, ids row by row.
    fn grid(w: usize, h: usize) -> Vec<Vec<usize>> {
        let right = (0..w * h)
            .filter(move |i| i % w + 1 < w)
            .map(|i| (i, i + 1));
        let down = (0..w * (h - 1)).map(move |i| (i, i + w));
        graph(w * h, right.chain(down))
    }

    /// Every drone on exactly one host, host h holding exactly `capacity[h]`.
    fn assert_capacities(p: &Placement, capacity: &[usize]) {
        assert_eq!(p.hosts(), capacity.len());
        let mut all: Vec<usize> = Vec::new();
        for (h, &c) in capacity.iter().enumerate() {
            let on = p.drones_on(h);
            assert_eq!(on.len(), c, "host {h}");
            assert!(on.iter().all(|&i| p.host_of(i) == h));
            all.extend(on);
        }
        all.sort_unstable();
        assert_eq!(all, (0..p.n()).collect::<Vec<_>>());
    }

    #[test]
    fn even_capacity_gives_the_remainder_to_the_first_hosts() {
        assert_eq!(Placement::even_capacity(16, 3), vec![6, 5, 5]);
        assert_eq!(Placement::even_capacity(17, 3), vec![6, 6, 5]);
        assert_eq!(Placement::even_capacity(2, 4), vec![1, 1, 0, 0]);
        assert_eq!(Placement::even_capacity(5, 0), Vec::<usize>::new());
    }

    #[test]
    fn capacities_are_respected_on_several_graphs() {
        let graphs = [
            ring(30),
            path(30),
            complete(30),
            grid(6, 5),
            graph(30, (1..30).map(|i| (0, i))), // a star
            graph(30, Vec::new()),              // no edges
            ring_with_chords(30),
        ];
        let capacities: [&[usize]; 5] = [&[30], &[15, 15], &[10, 0, 20], &[1, 2, 3, 24], &[0, 30]];
        for neighbours in &graphs {
            for capacity in capacities {
                let p = Placement::new(neighbours, capacity).unwrap();
                assert_capacities(&p, capacity);
                let sum: usize = p.cut_between(neighbours).iter().map(|c| c.2).sum();
                assert_eq!(p.cut_edges(neighbours), sum);
            }
        }
    }

    #[test]
    fn a_complete_graph_cuts_every_pair_across_hosts() {
        let k = complete(12);
        let p = Placement::new(&k, &[5, 7]).unwrap();
        assert_eq!(p.cut_edges(&k), 5 * 7);
        let p = Placement::new(&k, &[2, 4, 6]).unwrap();
        assert_eq!(p.cut_edges(&k), 2 * 4 + 2 * 6 + 4 * 6);
        assert_eq!(p.cut_between(&k), vec![(0, 1, 8), (0, 2, 12), (1, 2, 24)]);
    }

    #[test]
    fn two_interleaved_cliques_are_not_cut() {
        // Clique of the even ids and clique of the odd ids: id order would cut 32 edges.
        let cliques = graph(
            16,
            (0..16).flat_map(|i| {
                (0..i)
                    .filter(move |j| (i - j) % 2 == 0)
                    .map(move |j| (i, j))
            }),
        );
        let p = Placement::new(&cliques, &[8, 8]).unwrap();
        assert_eq!(p.cut_edges(&cliques), 0);
        assert_eq!(p.drones_on(0), (0..16).step_by(2).collect::<Vec<_>>());
        // The same with contiguous cliques, numbered the other way round.
        let cliques = graph(
            16,
            (0..16).flat_map(|i| (0..i).filter(move |j| i / 8 == j / 8).map(move |j| (i, j))),
        );
        assert_eq!(
            Placement::new(&cliques, &[8, 8])
                .unwrap()
                .cut_edges(&cliques),
            0
        );
    }

    #[test]
    fn a_ring_of_16_on_2_hosts_cuts_2() {
        let r = ring(16);
        let p = Placement::new(&r, &[8, 8]).unwrap();
        assert_capacities(&p, &[8, 8]);
        assert_eq!(p.cut_edges(&r), 2);
    }

    #[test]
    fn a_path_cuts_hosts_minus_one() {
        for hosts in 1..=6 {
            let line = path(50);
            let p = Placement::new(&line, &Placement::even_capacity(50, hosts)).unwrap();
            assert_eq!(p.cut_edges(&line), hosts - 1, "{hosts} hosts");
        }
        // Numbered out of order along the path: 0, 2, 4, …, 48, 49, 47, …, 1.
        let order: Vec<usize> = (0..50).step_by(2).chain((1..50).step_by(2).rev()).collect();
        let line = graph(50, order.windows(2).map(|w| (w[0], w[1])));
        let p = Placement::new(&line, &[20, 10, 20]).unwrap();
        assert_eq!(p.cut_edges(&line), 2);
    }

    #[test]
    fn a_ring_of_10000_in_4_hosts_cuts_the_optimum_4() {
        // Every part of a cycle split into H non-empty parts has ≥ 2 boundary edges, each
        // shared by 2 parts: at least H cut edges, reached by H contiguous arcs.
        let r = ring(10_000);
        let p = Placement::new(&r, &Placement::even_capacity(10_000, 4)).unwrap();
        assert_capacities(&p, &[2500; 4]);
        assert_eq!(p.cut_edges(&r), 4);
    }

    #[test]
    fn a_ring_with_chords_of_10000_in_4_hosts_cuts_no_more_than_4_arcs() {
        // 4 contiguous arcs cut 1 + 2 + … + 8 = 36 edges at each of their 4 ends.
        let r = ring_with_chords(10_000);
        let p = Placement::new(&r, &[2500, 2500, 2000, 3000]).unwrap();
        assert_capacities(&p, &[2500, 2500, 2000, 3000]);
        assert!(p.cut_edges(&r) <= 4 * 36, "{}", p.describe(&r, &[]));
    }

    #[test]
    fn the_same_input_gives_the_same_placement() {
        let g = grid(40, 25);
        let a = Placement::new(&g, &[300, 300, 400]).unwrap();
        let b = Placement::new(&g, &[300, 300, 400]).unwrap();
        assert_eq!(a, b);
        assert_eq!(Placement::from_hosts(a.as_slice().to_vec(), 3).unwrap(), a);
    }

    #[test]
    fn bad_placement_inputs_are_refused() {
        let r = ring(16);
        let e = Placement::new(&r, &[8, 7]).unwrap_err();
        assert!(
            matches!(e, HostsError::CapacitySum { sum: 15, n: 16 }),
            "{e}"
        );
        assert!(
            e.to_string()
                .contains("sum to 15 drones, but the swarm has 16"),
            "{e}"
        );
        let e = Placement::new(&r, &[]).unwrap_err();
        assert!(matches!(e, HostsError::Hosts { count: 0 }), "{e}");
        assert!(e.to_string().contains("must be 1..=64"), "{e}");
        let e = Placement::new(&r, &[0; MAX_HOSTS + 1]).unwrap_err();
        assert!(matches!(e, HostsError::Hosts { count: 65 }), "{e}");
        assert!(Placement::new(&r, &[usize::MAX, 17]).is_err());

        let mut bad = ring(4);
        bad[1] = vec![2, 0];
        let e = Placement::new(&bad, &[2, 2]).unwrap_err();
        assert!(matches!(e, HostsError::Graph { drone: 1, .. }), "{e}");
        assert!(e.to_string().contains("sorted ascending"), "{e}");
        let mut bad = ring(4);
        bad[2] = vec![1, 3, 9];
        let e = Placement::new(&bad, &[2, 2]).unwrap_err();
        assert!(e.to_string().contains("drone 9 is outside 0..4"), "{e}");
        let mut bad = ring(4);
        bad[0] = vec![1, 2, 3];
        let e = Placement::new(&bad, &[2, 2]).unwrap_err();
        assert!(
            e.to_string()
                .contains("lists 2, but drone 2 does not list 0"),
            "{e}"
        );
        let mut bad = ring(4);
        bad[3] = vec![0, 2, 3];
        let e = Placement::new(&bad, &[2, 2]).unwrap_err();
        assert!(
            e.to_string()
                .contains("drone 3: neighbours: lists the drone itself"),
            "{e}"
        );

        let e = Placement::from_hosts(vec![0, 1, 2], 2).unwrap_err();
        assert!(
            e.to_string().contains("drone 2: host 2 is outside 0..2"),
            "{e}"
        );
        assert!(Placement::from_hosts(vec![], 0).is_err());
    }

    #[test]
    fn for_hosts_takes_drones_from_the_file_or_splits_evenly() {
        let r = ring(16);
        let mut file = HostsFile::loopback(3, 17447);
        let p = Placement::for_hosts(&file, &r).unwrap();
        assert_capacities(&p, &[6, 5, 5]);
        for (host, drones) in file.hosts.iter_mut().zip([2, 10, 4]) {
            host.drones = Some(drones);
        }
        assert_capacities(&Placement::for_hosts(&file, &r).unwrap(), &[2, 10, 4]);

        file.hosts[2].drones = Some(5);
        let e = Placement::for_hosts(&file, &r).unwrap_err();
        assert!(matches!(e, HostsError::DronesSum { sum: 17, n: 16 }), "{e}");
        assert!(
            e.to_string().contains("sum to 17, but the swarm has 16"),
            "{e}"
        );

        file.hosts[0].drones = None;
        let e = Placement::for_hosts(&file, &r).unwrap_err();
        assert_eq!(
            e.to_string(),
            "hosts file: host 0 (\"h0\"): drones: not given, but host 1 (\"h1\") gives it; \
             give `drones` on every host or on none"
        );
    }

    #[test]
    fn describe_names_hosts_drones_and_cut() {
        let r = ring(16);
        let names = ["a".to_string(), "b".to_string()];
        let p = Placement::new(&r, &[8, 8]).unwrap();
        assert_eq!(
            p.describe(&r, &names),
            "2 hosts: a 8 drones, b 8 drones; 2 of 16 graph edges cut (a–b 2)"
        );
        let p = Placement::new(&r, &[16]).unwrap();
        assert_eq!(
            p.describe(&r, &[]),
            "1 host: h0 16 drones; 0 of 16 graph edges cut"
        );
    }

    proptest! {
        /// Property: on any graph and any capacities summing to N, every drone is placed
        /// on exactly one host, each host holds exactly its capacity, the same input gives
        /// the same placement, and the cut is never above id order's (drones
        /// `0..capacity[0]` on host 0, and so on).
        #[test]
        fn placement_respects_capacities_and_never_loses_to_id_order(
            (n, pairs) in (1usize..40).prop_flat_map(|n| {
                (Just(n), prop::collection::vec((0..n, 0..n), 0..4 * n))
            }),
            splits in prop::collection::vec(0usize..=1000, 0..5),
        ) {
            let neighbours = graph(n, pairs);
            let mut cuts: Vec<usize> = splits.iter().map(|s| s * n / 1000).collect();
            cuts.sort_unstable();
            let capacity: Vec<usize> = std::iter::once(0)
                .chain(cuts.iter().copied())
                .zip(cuts.iter().copied().chain(std::iter::once(n)))
                .map(|(lo, hi)| hi - lo)
                .collect();
            let p = Placement::new(&neighbours, &capacity).unwrap();
            assert_capacities(&p, &capacity);
            prop_assert_eq!(&p, &Placement::new(&neighbours, &capacity).unwrap());
            let naive = Placement::from_hosts(id_order(&capacity), capacity.len()).unwrap();
            prop_assert!(p.cut_edges(&neighbours) <= naive.cut_edges(&neighbours));
        }

        /// Property: each improvement lowers the cut by exactly the gains it counted, and
        /// keeps every host's number of drones.
        #[test]
        fn improvement_lowers_the_cut_by_its_counted_gain(
            (n, pairs, start) in (2usize..40).prop_flat_map(|n| {
                (
                    Just(n),
                    prop::collection::vec((0..n, 0..n), 0..4 * n),
                    prop::collection::vec(0u16..4, n),
                )
            }),
        ) {
            let neighbours = graph(n, pairs);
            let (improved, gained) = improve(&neighbours, 4, start.clone());
            prop_assert!(gained >= 0);
            prop_assert_eq!(
                cut_of(&improved, &neighbours) as i64,
                cut_of(&start, &neighbours) as i64 - gained
            );
            let count = |a: &[u16], h| a.iter().filter(|&&x| x == h).count();
            for h in 0..4 {
                prop_assert_eq!(count(&improved, h), count(&start, h));
            }
        }
    }
}

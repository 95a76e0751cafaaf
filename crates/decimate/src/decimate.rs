//! The driver: \[GH97\]'s algorithm box.
//!
//! ```text
//! set up: normalise, lock non-manifold vertices, vertex quadrics (faces + boundary penalties),
//!         one candidate per edge in a heap
//! loop    pop the cheapest candidate; skip it if outdated; refuse it if a guard fails;
//!         else collapse, record, and re-queue the edges around the kept vertex
//! until   the face target is reached or the heap is empty; refused edges get a new pass
//!         while the last pass made progress
//! ```
//!
//! The set-up (vertex records with their quadrics, the fan analysis, the first candidates) runs
//! on rayon's pool, per vertex or per block of vertices, and is joined in vertex order, so it
//! gives the same bits at any thread count; it was a sixth of the run on the million-face mesh.
//! With a pool of one thread it runs on the calling thread instead (`sweep.rs`). The loop
//! itself is sequential: every collapse changes what the next one sees.
//!
//! # Local rounds
//! Greedy order is random in space. On a mesh whose data outgrow the last-level cache (from
//! `2^17` vertices, see `Local::DEFAULT`) nearly every vertex a collapse reads is then a
//! cache miss, so the loop starts with local rounds (`State::local_rounds`) instead:
//!
//! ```text
//! cells   the vertices in runs of a Morton-ordered grid, >= 4096 per cell (`cells.rs`)
//! round   threshold t = the median cost of the candidates around a sample of the vertices;
//!         for each cell in order: warm its data up (a sweep of prefetches), build its queue
//!         from its stash, collapse greedily while the cheapest candidate costs <= t, and
//!         drain the queue's current candidates back into the stash
//! until   the mesh has at most 8x the target's faces (or a round removed under a tenth)
//! then    the global queue, from the candidates in the stashes, to the target
//! ```
//!
//! Every candidate goes to the stash (or, during its turn, the queue) of its smaller
//! endpoint's cell, whichever cell's collapse made it, so no edge is lost between rounds;
//! one whose cell already had its turn in this round waits for the next. Within a cell the
//! order is the exact greedy one, across cells the collapses of a round cost at most its
//! threshold, and each round's threshold is 4-6x the previous one's (the median of the costs
//! left, on igea-loop-1m), so the order is greedy up to that band. The last 8x of the
//! faces, where the collapses that shape the result are made, come from the global queue in
//! exact order (`LOCAL_UNTIL` says why 8 and not 4). A cell's first queue is planned when
//! the first round reaches it, so that planning its edges brings its data in; later turns
//! warm a cell up with prefetches of its members' records, lists and faces (independent
//! loads, which overlap) before its collapses read them. One queue at a time, built for the
//! turn and drained after it, keeps the queue's storage in cache too: with a queue per cell,
//! growing ~260 queues' buckets in fresh memory (reallocations, fresh allocator pages, first
//! touch) took about 7 % of the run, and the peak memory was 396 MB against 303 MB now.
//!
//! Quality, `scripts/sweep_decimation.py` on igea-loop-1m (geometric means of the ratios to
//! pymeshlab's Hausdorff distances, full to coarse and coarse to full, mean / max, each
//! distance measured in a fresh process; 2026-12-17 13:05-13:17), local rounds against exact
//! greedy: over 4000-6000 faces (5 targets) 0.790 / 0.786 and 0.796 / 0.770 against 0.783 /
//! 0.766 and 0.788 / 0.750; over 18000-22000 (3 targets) 0.744 / 0.769 and 0.755 / 0.871
//! against 0.742 / 0.769 and 0.752 / 0.862; every distance below pymeshlab's at all 16
//! (target, method) pairs, the worst single ratio 0.974 (exact greedy's 0.981), both the
//! coarse-to-full maximum. The means move by under 1 %, the maxima within the spread that
//! any change of order gives. On the pebble cut into 40 cells the mean distance from the
//! input to the coarse mesh is 2 % below exact greedy's (the test allows 5 % above).
//!
//! `Params::exact_greedy` turns the rounds off. Everything stays deterministic: the cells,
//! the thresholds and the order of the cells depend on the positions and the numbering only.
//!
//! # Where the time goes
//! Single-threaded on igea-loop-1m to 5000 faces, timers around each step (they add about
//! 0.1 s), before -> after the changes below: set-up 0.23 -> 0.21 s, first candidates 0.19 ->
//! 0.16 s, queue pops 0.19 -> 0.24 s, the touch of each collapse's surroundings 0.63 -> 0.48 s,
//! guards 0.27 -> 0.28 s, collapse and record 0.25 -> 0.23 s (the history's pushes about 0.1 s
//! of it, mostly first-touch page faults), re-queueing 0.32 -> 0.27 s; 2.12 -> 1.89 s in all.
//! The touch is memory latency: four or five dependent loads per collapse (slot -> face list
//! -> faces -> corners and their lists), ~200 ns each on this machine with 4 KiB pages; the
//! guards, the collapse and the re-queueing then find their data in cache. Changes that kept
//! every output bit and helped: the touch level by level and without branches on loaded data,
//! version stamps next to the list slots, the radix heap's buckets handing their storage down
//! (peak memory 395 -> 341 MB), the closed-disk fast path of the fan analysis, marks instead of
//! linear searches in re-queueing, no counting pass in the list merge: 0.91x the time of the
//! previous build (median of 8 alternated pairs, 1 thread).
//!
//! Where it stands (2026-12-17 10:55-11:02, `scripts/compare_decimation.py --rounds 7`, 1
//! thread), as a ratio to fast-simplification's time, cold / warm: igea-loop-1m to 5000
//! faces 0.76 / 0.78, to 20000 0.79 / 0.77, the bunny at 1 % 0.72 / 0.83, rocker-arm at 1 %
//! 1.10 / 1.20 (calls of 36-54 ms); the same build again at 12:15-12:22: 0.72 / 0.79, 0.72 /
//! 0.75, 0.86 / 0.85 and 1.02 / 1.34 (rocker-arm 42 / 39 ms against 42 / 32 ms), and at
//! 12:44-12:50 0.75 / 0.72, 0.72 / 0.86, 0.80 / 1.07 and 0.91 / 1.35: on the small meshes a
//! run's ratio moves by 0.2 with the host. Exact greedy took 1.26 / 1.24 and 1.03 / 1.38 on
//! igea-loop-1m that morning: its loop's chain of dependent loads in greedy cost order
//! (random in space) is what the local rounds avoid. After the branch-free changes (see
//! "Mispredicted branches" below), at 15:03-15:09: 0.73 / 0.83, 0.70 / 0.71, 0.76 / 0.95 and
//! 0.94 / 1.52 (rocker-arm 29 / 26 ms against 29 / 19 ms), and two more runs of the small
//! meshes: the bunny 0.73 / 0.95 and 0.65 / 0.89, rocker-arm 0.81 / 1.18 and 1.01 / 1.28.
//!
//! Built for x86-64-v3 (`.cargo/config.toml`, from 17:00 that day; the same output bits),
//! 17:00-17:17: 0.68 / 0.65, 0.64 / 0.60, 0.59 / 0.74 and 0.81 / 1.08, then 0.55 / 0.68, 0.70 /
//! 0.74, 0.59 / 0.78 and 0.77 / 0.93 (rocker-arm 36 / 31 ms against 50 / 36 ms), and the small
//! meshes alone five more times (16:36-17:34): the bunny 0.56-0.71 / 0.68-0.88, rocker-arm
//! 0.69-0.75 / 0.87-1.02 (0.87, 0.90, 0.91, 1.02, 1.01): rocker-arm's warm call is at
//! fast-simplification's time, within the host's spread, not below it. Against the baseline build of the same code the v3 build took 0.89x the time on
//! rocker-arm, 0.91x on the bunny and 0.93x on igea-loop-1m to 20000 faces.
//!
//! That evening the host was quieter at first: fast-simplification's warm call on rocker-arm
//! took 15-16 ms (29-36 ms in the afternoon's runs), and the build above measured 0.93 / 1.37,
//! 1.22 / 1.62 and 0.94 / 1.36 there (18:09-18:20, three runs of 7 rounds; the bunny 0.82 /
//! 1.14): the afternoon's parity was the host's.
//! Five changes followed, each with the same output bits on the ten cases: the set-up's
//! sweeps on the calling thread when rayon's pool has one thread (`sweep.rs`), no prefetching
//! below [`PREFETCH_FROM`], the face checks decided on squares (`guards::by_squares`), the
//! first candidates from the closed-disk test's mask ([`Vertex::first_above`]) and the
//! polish's closest points four faces at a time (`closest.rs`). Rocker-arm's call is now 122.7
//! million instructions, all in the calling thread, against 107.1 + 21.4 million (callgrind).
//! `--steady 3` adds a third ratio, the median of calls 3-5 (cubist's second call still
//! faults in about three fresh huge pages, see `examples/decimate_file.rs`), cold / warm /
//! steady, `--rounds 7` for all four cases: before the last change, 18:59-19:05, igea-loop-1m
//! to 5000 faces 0.64 / 0.72 / 0.70, to 20000 0.69 / 0.78 / 0.72, the bunny 0.78 / 0.99 /
//! 0.89, rocker-arm 0.87 / 1.11 / 1.08 (15.8 / 14.9 ms steady); with all five, 19:17-19:24,
//! as the host grew busy: 0.63 / 0.69 / 0.69, 0.70 / 0.75 / 0.69, 0.72 / 1.01 / 0.83 and
//! 0.69 / 0.83 / 0.83 (19.7 / 23.7 ms), and the small meshes alone at 19:25-19:27 (9 rounds)
//! 0.71 / 0.78 / 0.72 and 0.73 / 0.95 / 0.81 (27.1 / 35.7 ms). So on a busy host every ratio
//! is below 1; on a quiet one rocker-arm's warm and steady calls are 8-11 % above
//! fast-simplification's and the bunny's warm call at it. Tried that evening and dropped:
//! the refill in one pass with each bucket's smallest key as the new `last` (the same pops;
//! 13.4 -> 17.1 million instructions in the refills, 1.07x the time), a bounding ball per face
//! to skip closest-point tests in the polish (1.01x), Ericson's region tests without branches
//! one face at a time (1.03x), candidates aligned to 16 bytes (1.01x), the polish with 10,000
//! samples at least (0.97x the time for maxima 6-10 % higher: rocker-arm 1.61 % against 1.51 %
//! full to coarse; not taken, as before), one block for the first candidates (the second
//! call's fresh huge pages moved to the loop and the polish), glibc's allocator (rocker-arm's
//! warm call the same, the bunny 0.94 against 0.88 warm, igea-loop-1m 0.84 against 0.74) and
//! mimalloc without transparent huge pages (`MIMALLOC_ALLOW_THP=0`; each process run after a
//! fast-simplification worker as the script does, 9 rounds, medians cold / warm / steady):
//! rocker-arm 20.8 / 17.6 / 15.7 ms against 20.6 / 21.3 / 15.6 ms, but the bunny 91.7 / 81.7 /
//! 70.5 against 74.5 / 78.2 / 70.2 ms: the huge pages spare the bunny's first call thousands
//! of small faults and cost rocker-arm's second call its three fresh ones. No setting wins
//! both, and mimalloc's options are set only by the environment or an `unsafe` call.
//!
//! Later that evening (20:30-21:45), three changes, each with the same output bits on the ten
//! cases: mimalloc's v2 line instead of v3 (the workspace's `Cargo.toml` says why: half the
//! huge pages, one fresh one in a process's second call instead of two, peak memory on
//! igea-loop-1m to 5000 faces 264 MB against 294-299 MB), the closed-disk test's searches as
//! compares of eight lanes (1.4 % fewer instructions, time within the noise) and the
//! candidates planned four edges at a time (`QuadricX4` in `quadric.rs`: 0.92x / 0.93x the
//! time in steady state, 10 and 8 rounds of A B B A; one at a time each plan waited on its
//! solve's two divisions). Rocker-arm's call is now 117.1 million instructions. With mimalloc
//! v2 alone (20:46-20:58, `--rounds 7 --steady 3`): 0.60 / 0.70 / 0.75, 0.67 / 0.80 / 0.79,
//! the bunny 0.75 / 0.89 / 0.74, rocker-arm 0.92 / 1.27 / 0.96; with the closed-disk lanes
//! too, on a quiet host at 21:15 (9 rounds), the bunny 0.63 / 0.89 / 0.89 and rocker-arm 0.74
//! / 1.07 / 1.04 (15.9 / 15.2 ms). With all three, cold / warm / steady (`--rounds 9
//! --steady 3`, the bunny and rocker-arm; igea-loop-1m with `--rounds 5`, a busier host):
//! igea-loop-1m to 5000 faces 0.67 / 0.72 / 0.70, to 20000
//! 0.75 / 0.93 / 0.98 (rounds disturbed by the host: cubist's steady calls 1.74 s where they
//! take 1.2 s), the bunny 0.73 / 0.80 / 0.80 and 0.86 / 1.02 / 0.83, rocker-arm 0.77 / 1.14
//! / 0.90 and 0.87 / 1.22 / 0.91 (16.8 / 19.8 and 16.2 / 17.2 ms steady). Rocker-arm's first
//! and later calls are now below fast-simplification's; its second call is not. Doubling
//! the face checks (each face checked twice) had taken the call to 1.15x the time for 11.7 %
//! more instructions, so the loop's own work counts; but not every cut of it showed: the
//! face checks four at a time in lanes (the same bits; gathering the corners into lanes cost
//! most of what the lanes saved, 122.7 -> 121.3 million instructions, 1.06x the time, noisy),
//! the touch off on small meshes (8 million fewer instructions, 1.01x: it overlaps the
//! records' L2 misses), a touch of the records only (3 million fewer, 0.99x), the plan moved
//! ahead of the topological guards (1.00x) and the closed-disk lanes rebuilt from the faces
//! instead of loaded from the list just stored (to dodge a failed store-to-load forwarding;
//! 1.03x) were dropped. On the second call: a fresh 2 MB page faults in 0.3 ms here, or
//! 2.5-3.6 ms when the virtual machine's host has to back it (first touches of a map advised
//! for huge pages, both within a minute); mimalloc's arena grew 11.7 -> 12.4 -> 12.8 MB over a
//! process's first three calls (a probe of every allocation of 32 KB or more: the same
//! allocations in the same order, landing a little differently), and neither
//! `MIMALLOC_PURGE_DELAY`, `MIMALLOC_ARENA_EAGER_COMMIT` nor `MIMALLOC_EAGER_COMMIT_DELAY` kept
//! the second call from faulting one page. The second call was also slower when the process
//! started 0.3 or 1.5 s after the fast-simplification worker had exited (27.0-29.0 ms against
//! 24.3-25.0 ms for calls 3-5 on a busy host), and with a spin of 0.3 or 1 s before the first
//! call (the worker's imports busy its core for about a second first: 1.17 and 1.08 against
//! 1.20), so neither the core's clock nor the worker's exit explains it; the set-up without
//! rayon's pool (no worker thread started) measured 0.94x steady in one run and 1.03x in the
//! next.
//!
//! At 22:30-23:30 that night, five changes, each with the same output bits on the ten cases:
//! release builds that abort on a panic (the workspace's `Cargo.toml`; 3 % fewer instructions,
//! 0.97x / 0.95x the time on rocker-arm / the bunny), the closed-disk test finding every
//! face's successor on its own before walking a table of them (it had been a chain of
//! dependent compares: 7 % of rocker-arm's samples for 3 % of its instructions, now 3.6 %;
//! 0.97x / 0.96x), its mask without branches (first_above 1.6 % -> 1.0 % of the samples) and
//! the polish's closest face per sample chosen without branches over all four lanes (0.965x /
//! 0.97x), then small arrays listed instead of mapped in the frame mapping and the quadric
//! sums (`array::map` had compiled to out-of-line calls, 32,000 on rocker-arm: 114.2 against
//! 115.2 million instructions, 0.99x). Against the build before the first four, medians of
//! calls 3-6 of alternated processes (`RAYON_NUM_THREADS=1`, 23:15): 0.925x the time on
//! rocker-arm (13.9 against 15.0 ms, 16 rounds) and 0.925x on the bunny (61.5 against 66.5 ms,
//! 8), 115.2 against 117.0 million instructions on rocker-arm. `--rounds 15 --steady 3`, four
//! runs of the small meshes (23:09-23:26, before the fifth change): rocker-arm 0.64 / 0.92 /
//! 0.87, 0.70 / 0.96 / 0.87, 0.94 / 1.39 / 0.90 and 0.73 / 1.06 / 0.83, the bunny 0.59 / 0.77
//! / 0.69, 0.60 / 0.80 / 0.76, 0.55 / 0.74 / 0.75 and 0.59 / 0.76 / 0.73; igea-loop-1m
//! (`--rounds 5`, 23:00-23:06, before the last two changes) 0.63 / 0.74 / 0.73 to 5000 faces
//! and 0.66 / 0.74 / 0.75 to 20000. Rocker-arm's second call is what moves: in the 0.94 / 1.39
//! run its first two calls took 23 and 21 ms and its later ones 13.5. Counted in the process
//! (`/proc/self/stat`, each process after a fast-simplification worker as the script runs
//! them), the second call faults exactly one page, a 2 MB transparent huge page, and the later
//! calls none; the same fault cost 0-12 ms (second calls of 14.0-25.9 ms against 13.3-14.8 ms
//! for the later ones), with no compaction stall (`/proc/vmstat`), so it is the host backing a
//! fresh page. Touching 16 MB and freeing it before the first call, with mimalloc's purging
//! off, took the first two calls to 15.1 / 14.6 ms against 23.2 / 20.2: fresh memory is what
//! the first and second calls pay for on this machine. Tried and dropped there: a pool of the
//! decimator's large buffers kept between calls (the fresh page moved to the third call, and
//! more of them), each face of a collapse's fan sent to its list without a branch (1.04x), the
//! neighbours of a re-queued vertex deduplicated by compares of eight lanes instead of marks
//! (1.03x), one division per closest-point test instead of four (within the noise), the
//! refill's minimum without a branch (a larger share of the samples), `#[inline(always)]` on
//! `evaluate` and `collapse` (1.13x) or `#[inline(never)]` on the re-queueing (1.07x),
//! `MIMALLOC_PURGE_DELAY=-1` (the second call 2.7 ms faster in one run and no faster in the
//! next), jemalloc with its purging off (the first two calls 26.2 / 20.4 ms against 18.1 /
//! 16.0), the history's and the fan's small copies pushed one by one instead of by `memcpy`
//! (more instructions, no faster) and rayon's pool started before the mesh is read (the second
//! call still faults its one page).
//!
//! What backs a fresh page here (2026-12-18): this virtual machine's kernel runs free page
//! reporting (`page_reporting.page_reporting_order=11` on its command line, `virtio_balloon`):
//! free blocks of 8 MB go back to the host about two seconds after they are freed, and the
//! host backs them again at their next first touch. A process started right after the
//! fast-simplification worker gets pages the worker freed a moment ago, still backed; started
//! three seconds later (`callsfs`-style rounds, 8 of them), rocker-arm's first three calls took
//! 20.6 / 19.3 / 15.1 ms and the later ones 13.1, against fast-simplification's 24.4 / 15.0.
//! The one fresh 2 MB region of the second call comes from the allocator's layout: mimalloc
//! places the same allocations a little differently in each call (the same way in every
//! process: one probe of every allocation of 4 KB or more, six calls, found the region's
//! first touch at the same call and the same allocation every time). Tried that night and
//! dropped, each moving the fresh region rather than removing it: the queue's main bucket
//! reserved at twice its first candidates instead of doubling once (the new region then
//! held the reserved bucket), the first candidates in one block (two new regions), every
//! bucket reserved at the capacity it reached in the previous call (three over five calls),
//! and snmalloc instead of mimalloc (first calls 19.5 / 16.3 / 15.2 ms against 14.3 / 13.0 /
//! 13.1, 2,500 small faults in the first). No allocator setting reachable without `unsafe`
//! (`MIMALLOC_ALLOW_THP=0`, `MIMALLOC_PURGE_DELAY=-1`, both) made the second call reliably
//! faster in 12-round runs. The same build measured a warm ratio of 1.02 at 00:31
//! (`--rounds 15 --steady 3`: rocker-arm 0.63 / 1.02 / 0.91, 13.4 / 14.6 ms steady; the bunny
//! 0.55 / 0.85 / 0.81), and in two 12-round runs of the call positions alone a second call of
//! 14.71 against 14.74 ms and of 13.44 against 14.59 ms.
//!
//! Rocker-arm's warm gap was the work itself before the last changes: its call was 118 million
//! instructions in the calling thread (107.6 million built for x86-64-v3) and 0.575 million
//! mispredicted branches (callgrind, one thread), against fast-simplification's 100-106
//! million and 0.59 million, and the simulated cache misses are no more than
//! fast-simplification's (0.49 million 512 KB-L2 read misses against 0.62 million). Those
//! counts leave out rayon's worker thread, which with `RAYON_NUM_THREADS=1` runs the set-up's
//! parallel sweeps (the fan analysis, the first candidates): about 21 million instructions
//! more (`valgrind --tool=callgrind` without `--toggle-collect`, `wait_until_cold` inclusive).
//! Tried on the v3 build at 16:50-17:10 and dropped: naming 8 or 12 upcoming candidates
//! instead of 4 (`AHEAD`: the pops arriving with all four levels prefetched went from 17 %
//! to 55 % and 71 %, the call took 1.02x and 1.08x the time: the prefetches cost more than the
//! waits they save), the closed-disk test's walk without branches (`Fan::analyse` 7.4
//! against 5.8 million instructions, and the same 3.3-3.5 % of `perf record` samples), the
//! first candidates' neighbour list without branches (vector compares against a fixed list:
//! 4.6 against 3.3 million instructions and 115,000 fewer simulated mispredicts there, but
//! 6.2 % of the samples against 3.5 %, probably because each corner's store into the list
//! stalls the next corner's vector loads of it), a refill that finds the
//! cheapest candidate and moves the current ones in two loops instead of `retain` (21.3
//! against 13.5 million instructions), the receiving buckets of a large refill sized from
//! its count (0.1 million fewer instructions), and rayon's pool run on the calling thread
//! (`use_current_thread`: 1.00x / 0.98x, 12 rounds). Also tried there that afternoon and dropped: the local rounds on all meshes
//! (161 million instructions with cells of 1024 or 4096 vertices), fat LTO with one codegen
//! unit (the same instruction count), glibc's allocator instead of mimalloc (1.12-1.17x the
//! time), a branch-free neighbour list in the first candidates (no fewer mispredicts: the
//! test `u > v` follows the numbering), prefetching the endpoints' input-unit positions one
//! collapse ahead (no change), and the polish with 10,000 samples at least instead of 20,000
//! (a third fewer samples on rocker-arm, where the whole polish is 11 % of the call, for
//! maxima 7-10 % higher: rocker-arm 1.61 % against 1.51 % full to coarse, the bunny 1.04 %
//! against 0.95 %).
//!
//! The small meshes run exact greedy. On rocker-arm (10,044 vertices, 9,944 collapses) one
//! call was 122 million instructions before those changes (`valgrind --tool=callgrind`, inclusive): `evaluate` 31 %
//! (the touch, the guards with the link condition's 4 %, the plan), the polish 15 %, `plan`
//! for the re-queued candidates 11 %, the queue's refills 11 %, `collapse` 10 %; in wall
//! time the polish is 12 % (`--no-polish` 0.88x, alternated). fast-simplification's
//! threshold sweeps do less per collapse (no history, no guards beyond a flip test, no
//! polish) and make Hausdorff maxima 4-5x cubist's on igea-loop-1m. Rocker-arm's vertex
//! records (1.3 MB) outgrow a core's 512 KB L2, so even there the touch and the prefetching
//! pay: without both, 1.06x the time cold and 1.15x warm (8 rounds of A B B A). Tried on
//! rocker-arm on 2026-12-17 and dropped, none faster beyond the noise: local rounds with
//! cells of 512-2048 vertices (1.11x the time of 30-call runs, alternated: the rounds'
//! overhead), and in 8 rounds of A B B A each (cold / warm) every queue bucket reserved at an
//! eighth of the first candidates (1.02 / 0.99: the cold call's page faults are few),
//! mimalloc without transparent huge pages (`MIMALLOC_ALLOW_THP=0`: peak RSS 40 -> 12 MB, ten
//! times the faults, 1.06 / 1.04) or without purging (`MIMALLOC_PURGE_DELAY=-1`, 1.03 / 1.01).
//!
//! Mispredicted branches (the afternoon of 2026-12-17). `valgrind --tool=callgrind
//! --branch-sim=yes` on rocker-arm at 1 %, single-threaded, counted 1.24 million mispredicted
//! conditional branches in the call (fast-simplification's call: 0.59 million, measured as
//! the difference of two Python runs with and without it): at ~15-20 cycles each, 5-7 ms of
//! a 35 ms call. Most were tests on a face's corners (does it hold `b`, where is `v`, was this
//! neighbour seen) and searches with an early exit, whose outcome depends on the order of the
//! corners and which the predictor cannot learn. These now compute the answer arithmetically
//! and write to the next free place of a scratch list, which only a kept item takes (the
//! helpers are in `branch_free.rs`): the link
//! condition (`guards::Marks`), the re-queueing's neighbour list, the list of faces to check
//! in `evaluate`, the corner renaming in `collapse`, `Adjacency::remove` and
//! `Adjacency::merge`. With smaller changes (an occupancy mask of the queue's buckets, the
//! polish mapping each input vertex to the frame once and bounding its matches by the plane
//! distance, no `%` in `around`) the call went from 121.9 to 118.1 million instructions and
//! from 1.24 to 0.575 million mispredicted branches, the output byte for byte the same
//! (coarse mesh and history on rocker-arm, the bunny, fandisk, spot, bumpy, igea, cactus,
//! the Klein bottle, and igea-loop-1m to 5000 and 20000 faces). Time, rounds of A B B A
//! processes each taking the fastest and the median of 6 calls (`examples/decimate_file.rs
//! --repeat`): 0.88x / 0.88x on rocker-arm (20 rounds), 0.90x / 0.85x on the bunny (10). On
//! igea.ply to 5000 faces the mispredicts fell by a third (15.9 to 10.7 million), the
//! instructions by 0.4 %. A branch-free staleness filter in the queue's refill was tried and
//! dropped: 3.5 million more instructions for 34,000 fewer mispredicts on rocker-arm.
//!
//! First touch of fresh memory: on this machine (a virtual machine whose host backs guest
//! pages lazily) the kernel zeroes fresh pages at under 1 GB/s, so a process's first
//! decimation of igea-loop-1m spent 0.44 s of about 1.9 s (`perf record`, `clear_page_erms`)
//! touching its ~330 MB for the first time: the vertex records 93 ms, the queue's buckets
//! growing 95 ms, the initial candidates 88 ms, the history 82 ms. The share depends on the
//! host's state: 25 % of the samples in that run, 7 % in one an hour later. A second call in
//! the same process reuses the allocator's pages; `examples/decimate_file.rs --repeat 2`
//! times both, and `scripts/compare_decimation.py` compares each state with
//! fast-simplification's same state (its own first call pays the same kind of cost: 1.93 s
//! against 1.31 s for the next, to 20000 faces).
//!
//! The queue's staleness filter on one byte per vertex (see [`crate::queue::Queue::pop`])
//! took simulated 1 MB last-level-cache read misses from 50.6 to 44.1 million
//! (`valgrind --tool=cachegrind --cache-sim=yes --LL=1048576,16,64`), output unchanged.
//!
//! Prefetching ahead (`State::prefetch_upcoming`): after each pop, the queue names the
//! candidates it will probably hand out next (`Queue::upcoming`: the end of bucket 0 and the
//! small buckets after it; on igea-loop-1m to 20000 faces 82 % of the pops were among the
//! four named one collapse earlier) and each gets one more level of its chain of dependent
//! loads as prefetch hints: its endpoints' slots and records, then their face lists, their
//! faces, the records of the corners around them. 18 % of the pops arrived with all four
//! levels prefetched, 39 % with three or more. Plain loads issued that early would stall
//! retirement; `prefetcht0` (through `safe_arch`, see `prefetch.rs`) does not. Rounds of
//! A B B A on a noisy host: median round ratios 0.956 cold and 0.935 warm to 20000 faces (8
//! rounds), 0.953 and 0.949 to 5000 (6 rounds), the output byte for byte the same. (An A/A
//! run of alternated pairs gave 0.94 and 0.905: single pairs are noise here, rounds less so.)
//!
//! Both kinds of prefetching run only on meshes of [`PREFETCH_FROM`] vertices or more, whose
//! data outgrow the last-level cache; below that they cost more than they spare.
//!
//! The set-up's sweeps over the vertices (the vertex records, the first candidates) prefetch
//! the same way, eight and sixteen vertices ahead (`prefetch_sweep`): warm, on igea-loop-1m,
//! the first candidates took 0.13-0.20 s against 0.17-0.24 s and the vertex records (then
//! with the face quadrics gathered per vertex) 0.16-0.22 s against 0.20-0.23 s (timers, three
//! runs of three calls). The face quadrics are now scattered in face order, each computed
//! once, with the corners prefetched sixteen faces ahead (see `State::new`).
//!
//! Tried and dropped:
//! - Cost bands: queue keys rounded down to 3 significant bits of their `f32` mantissa, so that
//!   candidates within 9 % of each other pop last-in first-out, i.e. mostly around the last
//!   collapse, for locality. Same Hausdorff distances on igea-loop-1m to 20000 faces (0.0056
//!   / 0.064 % full to coarse), 3.7 % fewer instructions and 7 % fewer L1 misses, but only
//!   2 % fewer simulated 1 MB-cache misses: the next collapse in a band is rarely near the
//!   last one. Not worth making the greedy order exact only to 9 %.
//! - Each face's plane computed once (in parallel over faces) and gathered per vertex instead
//!   of recomputed at each of its three corners: the set-up went from 0.22 to 0.28 s, the
//!   51 MB plane array's page faults and traffic cost more than the arithmetic saved.
//! - The vertices (and faces) renumbered along a Morton curve, tried on reordered copies of the
//!   input (median index distance along an edge 140 000 -> 4): no faster with this build
//!   (2.10-2.21 s against 2.06-2.08 s, timers on), and keeping the outputs identical would need
//!   the input numbering for every tie, the history and the coarse mesh. The misses are DRAM
//!   latency whatever the order, not pages or TLB.
//! - Not touching the third corners' lists (the last level of the chain): touch 0.05 s
//!   faster, collapse 0.07 s slower. Deleting faces from those lists lazily would save at most
//!   that 0.05 s, against a liveness test in every loop over a fan; not done.
//!
//! Everything runs in a normalised frame: positions translated to the bounding box's centre,
//! divided by its diagonal and rounded to a grid of `2^-40` diagonals. The rounding makes the
//! frame exactly the same for a scaled copy of the mesh (scaling perturbs the last bits of the
//! normalised coordinates, the grid absorbs that), so costs, ties and therefore every decision
//! are identical at any scale. Positions written to the history and the coarse mesh are in
//! the input's units: an untouched vertex keeps its input coordinates bit for bit.

use cubist_mesh::geometry::Aabb;
use cubist_mesh::math::{Vec3, add, cross, dot, normalized, scale, sub};
use cubist_mesh::{Collapse, History, RemovedFace, TriMesh};
use wide::u32x8;

use crate::adjacency::Adjacency;
use crate::branch_free::{Compact, corner_of, holds, select};
use crate::cells::Cells;
use crate::guards::{self, FaceCheck, Guard, Marks};
use crate::prefetch::prefetch;
use crate::quadric::{Quadric, QuadricX4};
use crate::queue::{Candidate, Queue};
use crate::sweep::map_in_order;
use crate::vertex::{MASKED_FAN_MAX, UNKNOWN_FAN, Vertex};
use crate::{Error, Params, Rejections, Report, StopReason};

/// Grid of the normalised frame, in bounding-box diagonals (see the module doc). `2^-40` is
/// about 1e-12: far below any feature a scan resolves, far above the ~1e-16 perturbation a
/// scaling leaves in normalised coordinates.
const FRAME_GRID: f64 = 1.0 / (1u64 << 40) as f64;

/// A pass re-queues every edge refused in the previous one; passes stop when one makes no
/// collapse, or after this many (each costs one sweep over the edges, and past a few passes
/// the few collapses gained are not worth another sweep).
const MAX_PASSES: usize = 6;

/// The local rounds run while the mesh has more than this many times the target's faces;
/// the global queue makes the rest, in exact greedy order. With 4 the coarse-to-full
/// Hausdorff maximum on igea-loop-1m came out above exact greedy's at most targets (geometric
/// mean of the ratios to pymeshlab's over 4000-6000 faces 0.819 against 0.719, over
/// 18000-22000 0.823 against 0.765, one target at 0.995); with 8 it was 0.766 and 0.777, the
/// means unchanged, for 0-7 % more time (measured before the stashes, which changed the
/// order of ties: 0.789 and 0.777 since).
const LOCAL_UNTIL: usize = 8;

/// Each local round collapses up to this quantile of the current candidates' costs.
const ROUND_QUANTILE: f64 = 0.5;

/// Vertices sampled for a local round's threshold.
const SAMPLE_VERTICES: usize = 4096;

/// Progress is reported every this many collapses.
const PROGRESS_EVERY: usize = 4096;

/// The result of [`decimate`].
#[derive(Debug, Clone)]
pub struct Decimated {
    /// The coarse mesh, numbered as [`History::coarse_vertices`] and
    /// [`History::coarse_faces`]: `history.coarse_mesh(input) == coarse`.
    pub coarse: TriMesh,
    /// Every collapse, in order, in the input's numbering.
    pub history: History,
    /// What was achieved.
    pub report: Report,
}

/// Where the merged vertex goes.
#[derive(Debug, Clone, Copy)]
enum Placement {
    /// At endpoint `a` (the smaller index).
    A,
    /// At endpoint `b`.
    B,
    /// At the midpoint.
    Mid,
    /// At the quadric's minimiser (normalised frame).
    Optimal(Vec3),
}

/// A planned collapse of edge `(a, b)`, `a < b`.
#[derive(Debug, Clone, Copy)]
struct Plan {
    placement: Placement,
    position: Vec3,
    cost: f64,
    quadric: Quadric,
}

/// The mesh being decimated, in full numbering, and everything the loop needs.
struct State {
    /// Per-vertex working data, one cache-line pair per vertex.
    verts: Vec<Vertex>,
    /// Positions in the input's units.
    out: Vec<Vec3>,
    faces: Vec<[u32; 3]>,
    face_alive: Vec<bool>,
    vertex_alive: Vec<bool>,
    adj: Adjacency,
    marks: Marks,
    optimal_placement: bool,
    face_check: FaceCheck,
    max_error2: f64,
    frame: Frame,
    /// Whether the set-up's sweeps and the pops prefetch ahead (see [`PREFETCH_FROM`]).
    prefetch_ahead: bool,
    /// No collapse yet: every fan is the one the set-up analysed, so the masks of
    /// [`Vertex::first_above`] hold.
    fresh: bool,
    // Scratch, reused by every collapse.
    neighbours: Vec<u32>,
    /// The faces a collapse moves a corner of, and where that corner is in each.
    moved: Vec<(u32, usize)>,
    fan: Vec<u32>,
    removed_faces: Vec<RemovedFace>,
    gone: Vec<u32>,
    renamed: Vec<u32>,
}

/// The set-up's sweeps and the loop's pops prefetch ahead (`prefetch_sweep`,
/// `State::prefetch_upcoming`) on meshes with at least this many vertices, those whose data
/// outgrow the last-level cache: the size from which the local rounds run too. On a smaller mesh what they would
/// prefetch comes from the L2 or L3 cache soon enough, and issuing the hints costs more than
/// it spares. Rocker-arm at 1 %, rounds of A B B A processes of 20 calls (fastest / median
/// call): 0.97x / 0.98x the time without the sweeps' prefetches (8 rounds), and then 0.97x /
/// 0.95x without the pops' (6 rounds); the bunny at 1 % 0.96x / 0.96x without the pops'.
const PREFETCH_FROM: usize = Local::DEFAULT.min_vertices;

/// Decimates `mesh` by quadric edge collapses until `params`' target, recording every
/// collapse. `progress(done, planned)` is called every few thousand collapses with the
/// collapses made and the number the face target needs (an estimate: two faces per collapse).
///
/// Non-manifold vertices, vertices on non-manifold edges and the corners of faces with a
/// repeated vertex are locked (never collapsed), so any input is accepted; clean it first
/// ([`cubist_mesh::clean()`]) to let those regions simplify too.
///
/// # Errors
/// [`Error::NoTarget`] or [`Error::InvalidParameter`] for bad parameters,
/// [`Error::TooManyFaces`] past `u32::MAX / 3` faces.
pub fn decimate(
    mesh: &TriMesh,
    params: &Params,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Decimated, Error> {
    let local = if params.exact_greedy { Local::NEVER } else { Local::DEFAULT };
    decimate_with(mesh, params, local, progress)
}

/// When the local rounds run, and on which cells (see `State::local_rounds`).
#[derive(Debug, Clone, Copy)]
struct Local {
    /// The rounds run on meshes with at least this many vertices.
    min_vertices: usize,
    /// Vertices per cell (at least).
    cell_vertices: usize,
}

impl Local {
    /// On meshes whose working data outgrow the last-level cache: below `2^17` vertices
    /// (~30 MB of records, lists and faces, the L3 of this machine's core complex is 32 MB)
    /// the global queue's misses hit in L3, and the local rounds' approximation of the
    /// greedy order would buy nothing. Cells of 4096 vertices: a cell's data then take
    /// about a megabyte, the size of a core's L2.
    const DEFAULT: Self = Self { min_vertices: 1 << 17, cell_vertices: 4096 };
    /// `Params::exact_greedy`.
    const NEVER: Self = Self { min_vertices: usize::MAX, cell_vertices: 4096 };
}

/// [`decimate`] with the local rounds' settings given.
fn decimate_with(
    mesh: &TriMesh,
    params: &Params,
    local: Local,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Decimated, Error> {
    params.validate()?;
    let n_faces = mesh.n_faces();
    if n_faces > (u32::MAX / 3) as usize {
        return Err(Error::TooManyFaces { n_faces });
    }
    let target = params.target_face_count(n_faces);
    let planned = n_faces.saturating_sub(target).div_ceil(2);
    let mut state = State::new(mesh, params);
    let locked_vertices = state.verts.iter().filter(|v| v.locked).count();
    let mut history = History::new(mesh.n_vertices(), n_faces);
    // Each collapse of an interior edge deletes two faces and renames the corners of the
    // removed vertex's other faces, four at the average valence of six.
    history.reserve(planned, 2 * planned, 4 * planned);
    let mut rejected = Rejections::default();
    let mut faces_alive = n_faces;
    let mut passes = 0;
    let (local_rounds, mut left) =
        state.local_rounds(local, target, &mut faces_alive, &mut history, &mut rejected, &mut |n| {
            progress(n, planned)
        });
    let mut lookahead = Lookahead::default();
    let stop = loop {
        if faces_alive <= target {
            break StopReason::TargetReached;
        }
        passes += 1;
        // The first pass goes on from the candidates the local rounds left; later ones queue
        // every edge again, the refused ones included.
        let mut queue = left.take().unwrap_or_else(|| state.initial_queue());
        let before = history.len();
        while faces_alive > target {
            let Some(c) = queue.pop(|c| state.may_be_current(c), |c| state.is_current(c)) else { break };
            state.prefetch_upcoming(&queue, &mut lookahead);
            let deleted = state.try_collapse(c, &mut history, &mut rejected, |d| queue.push(d));
            faces_alive -= deleted;
            if deleted > 0 && history.len().is_multiple_of(PROGRESS_EVERY) {
                progress(history.len(), planned);
            }
        }
        if faces_alive > target && (history.len() == before || passes == MAX_PASSES) {
            break StopReason::NoValidCollapse;
        }
    };
    progress(history.len(), planned);
    let polished_vertices = if params.polish { state.polish(mesh, params, &mut history) } else { 0 };
    let coarse = state.coarse_mesh();
    let report = Report {
        input_faces: n_faces,
        target_faces: target,
        faces: coarse.n_faces(),
        vertices: coarse.n_vertices(),
        collapses: history.len(),
        max_error_rel: history.max_error().sqrt(),
        stop,
        passes,
        local_rounds,
        locked_vertices,
        rejected,
        polished_vertices,
    };
    debug_assert_eq!(report.faces, faces_alive);
    Ok(Decimated { coarse, history, report })
}

fn count(r: &mut Rejections, g: Guard) {
    match g {
        Guard::Link => r.link += 1,
        Guard::BoundaryBridge => r.boundary_bridge += 1,
        Guard::Tetrahedron => r.tetrahedron += 1,
        Guard::NormalFlip => r.normal_flip += 1,
        Guard::Sliver => r.sliver += 1,
        Guard::ErrorLimit => r.error_limit += 1,
    }
}

/// Rounds a normalised coordinate to the frame grid, to the nearest grid point with ties
/// away from zero (as `f64::round`). Without SSE4.1 in the target `f64::round` is a call into
/// libm, made nine times per sample by the polish; adding a signed half and truncating
/// through an integer gives the same result (zero's sign included) for the `|y| <= 2^39`
/// of a normalised coordinate, and `f64::round` serves the rest (and NaN).
#[inline]
fn to_grid(x: f64) -> f64 {
    let y = x / FRAME_GRID;
    let r = if y.abs() < (1u64 << 51) as f64 {
        ((y + 0.5f64.copysign(y)) as i64 as f64).copysign(y)
    } else {
        y.round()
    };
    r * FRAME_GRID
}

/// The normalised frame (see the module doc): the bounding box's centre and diagonal.
#[derive(Debug, Clone, Copy)]
struct Frame {
    center: Vec3,
    diag: f64,
}

impl Frame {
    fn of(mesh: &TriMesh) -> Self {
        match Aabb::of(mesh.positions()) {
            Some(b) if b.diagonal() > 0.0 => Self { center: b.center(), diag: b.diagonal() },
            _ => Self { center: [0.0; 3], diag: 1.0 },
        }
    }

    /// A position in the input's units, in the frame, on its grid.
    #[inline]
    fn to_frame(self, p: Vec3) -> Vec3 {
        // Listed, not mapped: `array::map` compiled to a call here.
        let [x, y, z] = scale(sub(p, self.center), 1.0 / self.diag);
        [to_grid(x), to_grid(y), to_grid(z)]
    }

    /// A position in the frame, in the input's units.
    #[inline]
    fn to_input(self, p: Vec3) -> Vec3 {
        add(scale(p, self.diag), self.center)
    }
}

/// Candidates prefetched ahead of their pop (see [`State::prefetch_upcoming`]).
const AHEAD: usize = 4;

/// The candidates seen among the queue's upcoming ones at the last collapse, with the level
/// of their loads prefetched so far. A candidate seen again gets the next level: each level
/// reads what the previous one prefetched a whole collapse earlier, so it no longer waits.
#[derive(Debug, Clone, Copy)]
struct Lookahead {
    ahead: [(Candidate, u8); AHEAD],
    n: usize,
}

impl Default for Lookahead {
    fn default() -> Self {
        Self { ahead: [(Candidate::new(0.0, 0, 0, 0), 0); AHEAD], n: 0 }
    }
}

impl Lookahead {
    fn level_of(&self, c: &Candidate) -> Option<u8> {
        self.ahead[..self.n].iter().find(|(d, _)| d == c).map(|&(_, l)| l)
    }
}

impl State {
    fn new(mesh: &TriMesh, params: &Params) -> Self {
        let n = mesh.n_vertices();
        let faces = mesh.faces().to_vec();
        let frame = Frame::of(mesh);
        let prefetch_ahead = n >= PREFETCH_FROM;
        let positions = mesh.positions();
        let pos: Vec<Vec3> = map_in_order(n, 1024, || (), |_, v| frame.to_frame(positions[v]));

        // Faces with a repeated corner have no edges to collapse; they are kept as they are and
        // their corners locked.
        let repeated = |f: &[u32; 3]| f[0] == f[1] || f[1] == f[2] || f[0] == f[2];
        let mut locked = vec![false; n];
        for f in &faces {
            if repeated(f) {
                for &v in f {
                    locked[v as usize] = true;
                }
            }
        }
        let adj = Adjacency::new(n, &faces, |fi| repeated(&faces[fi]));

        // Each vertex record on its own, in parallel: position, flags and the fan's analysis.
        let mut verts: Vec<Vertex> = map_in_order(n, 1024, Fan::default, |fan, v| {
            // The fan analysis reads the faces only.
            if prefetch_ahead {
                prefetch_faces_ahead(&adj, &faces, in_order(n), v);
            }
            let (manifold, boundary, first_above) = match closed_disk(v as u32, adj.faces_of(v), &faces) {
                Some(mask) => (true, false, mask),
                None => {
                    let (manifold, boundary) = fan.analyse(v, adj.faces_of(v), &faces);
                    (manifold, boundary, UNKNOWN_FAN)
                }
            };
            Vertex {
                pos: pos[v],
                locked: locked[v] || !manifold,
                boundary,
                pinned: params.lock_boundary && boundary,
                first_above,
                ..Vertex::default()
            }
        });

        // The face quadrics (each face's plane weighted by its area [GH97, section 5 / 6.2]),
        // scattered to the corners in face order: each vertex sums its faces in increasing
        // order, the same bits at any thread count as the gather per vertex this replaced,
        // which computed every face's plane at each of its three corners. Single-threaded on
        // igea-loop-1m the set-up went from 0.18-0.20 to 0.12-0.16 s (warm, timers); with two
        // threads, where the gather ran in parallel, it is unchanged (0.10-0.14 s). The
        // corners' records are prefetched sixteen faces ahead.
        const AHEAD_FACES: usize = 16;
        for (fi, f) in faces.iter().enumerate() {
            if let Some(g) = faces.get(fi + AHEAD_FACES).filter(|_| prefetch_ahead) {
                for &c in g {
                    let w = &verts[c as usize];
                    prefetch(&w.q.m[0]);
                    prefetch(&w.q.weight);
                    prefetch(&pos[c as usize]);
                }
            }
            if repeated(f) {
                continue;
            }
            if let Some(fq) = face_quadric(f.map(|c| pos[c as usize])) {
                for &c in f {
                    verts[c as usize].q.add(&fq);
                }
            }
        }
        drop(pos);

        // Boundary penalty quadrics [GH97, section 6.2], on each boundary edge once (from its
        // smaller endpoint), sequentially: an edge's quadric goes to both endpoints.
        let mut fan = Fan::default();
        for v in 0..n {
            if !verts[v].boundary {
                continue;
            }
            fan.analyse(v, adj.faces_of(v), &faces);
            for &(u, count, li) in &fan.edges {
                if count != 1 || (u as usize) < v {
                    continue;
                }
                let [p0, p1, p2] =
                    faces[adj.faces_of(v)[li as usize] as usize].map(|c| verts[c as usize].pos);
                let (pv, pu) = (verts[v].pos, verts[u as usize].pos);
                let e = sub(pu, pv);
                if let Some(m) = normalized(cross(sub(p1, p0), sub(p2, p0)))
                    .and_then(|face_normal| normalized(cross(e, face_normal)))
                {
                    let q = Quadric::plane(m, -dot(m, pv), params.boundary_weight * dot(e, e));
                    verts[v].q.add(&q);
                    verts[u as usize].q.add(&q);
                }
            }
        }
        let turn = params.max_normal_turn_deg.to_radians().cos();
        Self {
            out: mesh.positions().to_vec(),
            verts,
            face_alive: vec![true; faces.len()],
            faces,
            vertex_alive: vec![true; n],
            adj,
            marks: Marks::default(),
            optimal_placement: params.optimal_placement,
            face_check: FaceCheck { cos_max_turn: turn, min_quality: params.min_quality },
            max_error2: params.max_error_rel.map_or(f64::INFINITY, |e| e * e),
            frame,
            prefetch_ahead,
            fresh: true,
            neighbours: Vec::new(),
            moved: Vec::new(),
            fan: Vec::new(),
            removed_faces: Vec::new(),
            gone: Vec::new(),
            renamed: Vec::new(),
        }
    }

    /// One candidate per collapsible edge of the current mesh, from its smaller endpoint, in
    /// vertex order. Blocks of vertices are planned in parallel and joined in order, so the
    /// queue is the same at any thread count.
    fn initial_queue(&self) -> Queue {
        const BLOCK: usize = 4096;
        let n = self.verts.len();
        let blocks: Vec<Vec<Candidate>> = map_in_order(
            n.div_ceil(BLOCK),
            1,
            || (),
            |_, b| {
                // A closed mesh has three edges per vertex.
                let mut out = Vec::with_capacity(3 * BLOCK);
                self.plan_sweep(in_order(n), b * BLOCK..n.min((b + 1) * BLOCK), &mut out);
                out
            },
        );
        Queue::from_blocks(&blocks)
    }

    /// The queue entries of the edges from `v` to each of `us`, in order, to `push`; none for
    /// an edge that may never collapse (a locked endpoint, or both pinned). The quadric sums,
    /// minimisers and costs are computed four edges at a time (`QuadricX4`, the scalar bits in
    /// each lane); an edge placed otherwise than at its minimiser takes [`State::plan`].
    ///
    /// Planned one at a time, these were 13 % of rocker-arm's instructions at 1 % (the
    /// re-queued edges of every collapse and the first candidates).
    #[inline]
    fn candidates_to(&self, v: u32, us: &[u32], mut push: impl FnMut(Candidate)) {
        let record = &self.verts[v as usize];
        if record.locked {
            return;
        }
        for four in us.chunks(4) {
            // Lanes past the last edge repeat it.
            let lane = |l: usize| four[l.min(four.len() - 1)] as usize;
            let sums = QuadricX4::sums(&record.q, std::array::from_fn(|l| &self.verts[lane(l)].q));
            let (at, optimal) = sums.minimizers();
            let costs = sums.evals(at).to_array();
            for (l, &u) in four.iter().enumerate() {
                let (a, b) = if v < u { (v, u) } else { (u, v) };
                let (ra, rb) = (&self.verts[a as usize], &self.verts[b as usize]);
                if ra.locked || rb.locked {
                    continue;
                }
                let cost = if self.optimal_placement && optimal >> l & 1 != 0 && !ra.pinned && !rb.pinned {
                    costs[l]
                } else {
                    match self.plan(a, b) {
                        Some(plan) => plan.cost,
                        None => continue,
                    }
                };
                let stamp = self.adj.version(a as usize).wrapping_add(self.adj.version(b as usize));
                push(Candidate::new(cost, a, b, stamp));
            }
        }
    }

    /// `false` when a candidate is out of date for sure: [`State::is_current`] on the stamps'
    /// low bytes, which mostly hit in cache.
    #[inline]
    fn may_be_current(&self, c: &Candidate) -> bool {
        let low = self.adj.version_low(c.a() as usize).wrapping_add(self.adj.version_low(c.b() as usize));
        low == c.stamp() as u8
    }

    /// Whether a popped candidate still describes the current mesh.
    #[inline]
    fn is_current(&self, c: &Candidate) -> bool {
        // Stamps only grow and a removed vertex's is bumped at its removal, so the sum matches
        // only when neither endpoint changed or disappeared since the push.
        self.adj.version(c.a() as usize).wrapping_add(self.adj.version(c.b() as usize)) == c.stamp()
    }

    /// Placement and cost of collapsing `(a, b)`, `a < b` [GH97, section 4]: the quadric's
    /// minimiser when it is well conditioned, else the best of the endpoints and the midpoint;
    /// a pinned endpoint's position when one is pinned; `None` when both are.
    #[inline(always)]
    fn plan(&self, a: u32, b: u32) -> Option<Plan> {
        let (ai, bi) = (a as usize, b as usize);
        let q = self.verts[ai].q.sum(&self.verts[bi].q);
        let placement = match (self.verts[ai].pinned, self.verts[bi].pinned) {
            (true, true) => return None,
            (true, false) => Placement::A,
            (false, true) => Placement::B,
            (false, false) => match self.optimal_placement.then(|| q.minimizer()).flatten() {
                Some(p) => Placement::Optimal(p),
                None => {
                    let (pa, pb) = (self.verts[ai].pos, self.verts[bi].pos);
                    let mid = scale(add(pa, pb), 0.5);
                    let (ca, cb, cm) = (q.eval(pa), q.eval(pb), q.eval(mid));
                    // Ties go to the midpoint, then `a`: on a flat patch every choice costs 0
                    // and the midpoint keeps the triangles best shaped.
                    if cm <= ca && cm <= cb {
                        Placement::Mid
                    } else if ca <= cb {
                        Placement::A
                    } else {
                        Placement::B
                    }
                }
            },
        };
        let position = match placement {
            Placement::A => self.verts[ai].pos,
            Placement::B => self.verts[bi].pos,
            Placement::Mid => scale(add(self.verts[ai].pos, self.verts[bi].pos), 0.5),
            Placement::Optimal(p) => p,
        };
        Some(Plan { placement, position, cost: q.eval(position), quadric: q })
    }

    /// Runs every guard on collapsing `(a, b)`; on success, which endpoint is kept, which
    /// removed, and the plan.
    fn evaluate(&mut self, a: u32, b: u32) -> Result<(u32, u32, Plan), Guard> {
        let (ai, bi) = (a as usize, b as usize);
        self.touch_surroundings(a, b);
        // Branch-free tests on the corners, here and below (see `branch_free`).
        let n_shared =
            self.adj.faces_of(ai).iter().map(|&fi| holds(self.faces[fi as usize], b) as usize).sum();
        if guards::is_boundary_bridge(n_shared, self.verts[ai].boundary, self.verts[bi].boundary) {
            return Err(Guard::BoundaryBridge);
        }
        let (deg_a, deg_b) = (self.adj.degree(ai), self.adj.degree(bi));
        if guards::closes_tetrahedron(deg_a, deg_b, n_shared) {
            return Err(Guard::Tetrahedron);
        }
        if !guards::link_condition(&self.adj, &self.faces, &mut self.verts, &mut self.marks, a, b, n_shared) {
            return Err(Guard::Link);
        }
        let Some(plan) = self.plan(a, b) else { return Err(Guard::ErrorLimit) };
        if plan.quadric.weight > 0.0 && plan.cost > self.max_error2 * plan.quadric.weight {
            return Err(Guard::ErrorLimit);
        }
        // The faces that survive with a moved corner: those of `a` without `b` and of `b`
        // without `a`, listed first with the place of the moving corner.
        let mut moved = Compact::new(&mut self.moved, deg_a + deg_b);
        for (v, other) in [(a, b), (b, a)] {
            for &fi in self.adj.faces_of(v as usize) {
                let f = self.faces[fi as usize];
                moved.push((fi, corner_of(f, v)), !holds(f, other));
            }
        }
        let n = moved.len();
        for &(fi, k) in &self.moved[..n] {
            let f = self.faces[fi as usize];
            let before = f.map(|c| self.verts[c as usize].pos);
            let mut after = before;
            after[k] = plan.position;
            self.face_check.check(before, after)?;
        }
        // Keep the endpoint with the larger fan (fewer corners to rename), a pinned one
        // always; ties keep the smaller index.
        let keep_a = match (self.verts[ai].pinned, self.verts[bi].pinned) {
            (true, _) => true,
            (_, true) => false,
            _ => deg_a >= deg_b,
        };
        Ok(if keep_a { (a, b, plan) } else { (b, a, plan) })
    }

    /// Collapses candidate `c` if every guard passes, and then hands the new candidates of the
    /// edges around the kept vertex to `push`; returns the number of faces deleted (0 when
    /// refused, the guard counted in `rejected`).
    fn try_collapse(
        &mut self,
        c: Candidate,
        history: &mut History,
        rejected: &mut Rejections,
        push: impl FnMut(Candidate),
    ) -> usize {
        match self.evaluate(c.a(), c.b()) {
            Ok((kept, removed, plan)) => {
                let deleted = self.collapse(kept, removed, &plan, history);
                self.requeue_around(kept, push);
                deleted
            }
            Err(g) => {
                count(rejected, g);
                0
            }
        }
    }

    /// The local rounds (see the module doc): while the mesh has more than [`LOCAL_UNTIL`]
    /// times the target's faces, each round takes a cost threshold (a quantile of a sample of
    /// the current candidates' costs) and decimates the cells one after the other, each
    /// greedily from its own queue up to the threshold. Every candidate goes to its smaller
    /// endpoint's cell, so none is lost between rounds. Returns the number of rounds and the
    /// candidates left, for the global queue (`None` when no round ran).
    fn local_rounds(
        &mut self,
        local: Local,
        target: usize,
        faces_alive: &mut usize,
        history: &mut History,
        rejected: &mut Rejections,
        progress: &mut dyn FnMut(usize),
    ) -> (usize, Option<Queue>) {
        let n = self.verts.len();
        if n < local.min_vertices || *faces_alive <= target.saturating_mul(LOCAL_UNTIL) {
            return (0, None);
        }
        let cells = Cells::new(self.verts.iter().map(|v| v.pos), local.cell_vertices);
        // Between its turns a cell's candidates wait in a plain list, its stash: the queue is
        // built from it for the cell's turn and drained back into it afterwards (without the
        // outdated candidates), so that one queue's storage at a time serves every cell and
        // stays in cache, instead of a queue per cell growing its buckets in fresh memory. A
        // cell's first queue is planned when the first round reaches it (candidates pushed
        // there before are planned again then), which brings the cell's data into cache.
        let mut stashes: Vec<Vec<Candidate>> = vec![Vec::new(); cells.len()];
        let mut rounds = 0;
        'rounds: while *faces_alive > target.saturating_mul(LOCAL_UNTIL) {
            let Some(limit) = self.round_threshold() else { break };
            rounds += 1;
            let before = *faces_alive;
            for c in 0..cells.len() {
                let mut queue = if rounds == 1 {
                    stashes[c].clear();
                    self.cell_queue(cells.members(c))
                } else {
                    self.warm_up(cells.members(c));
                    Queue::from_blocks(&[std::mem::take(&mut stashes[c])])
                };
                while *faces_alive > target {
                    let popped = queue.pop_up_to(limit, |d| self.may_be_current(d), |d| self.is_current(d));
                    let Some(d) = popped else { break };
                    let deleted = self.try_collapse(d, history, rejected, |e| {
                        let t = cells.of(e.a()) as usize;
                        if t == c { queue.push(e) } else { stashes[t].push(e) }
                    });
                    *faces_alive -= deleted;
                    if deleted > 0 && history.len().is_multiple_of(PROGRESS_EVERY) {
                        progress(history.len());
                    }
                }
                stashes[c] = queue.drain_current(|d| self.is_current(d));
                if *faces_alive <= target {
                    break 'rounds;
                }
            }
            if (before - *faces_alive) * 10 < before {
                break;
            }
        }
        // Every cell was planned once a round has run to its end (a round cut short reached the
        // target); with no round, the global queue plans every edge itself.
        (rounds, (rounds > 0).then(|| Queue::from_blocks(&stashes)))
    }

    /// A queue of the candidates of the edges whose smaller endpoint is one of `members`
    /// (increasing), prefetching as [`State::initial_queue`] does.
    fn cell_queue(&self, members: &[u32]) -> Queue {
        let mut candidates = Vec::with_capacity(3 * members.len());
        self.plan_sweep(in_list(members), 0..members.len(), &mut candidates);
        Queue::from_blocks(&[candidates])
    }

    /// Appends to `out` the candidates of the edges above the `i`-th vertex of a sweep
    /// (`vertex_at`, see [`prefetch_sweep`]) for each `i` in `range`, in order, prefetching
    /// the vertices ahead.
    fn plan_sweep(
        &self,
        vertex_at: impl Fn(usize) -> Option<usize>,
        range: std::ops::Range<usize>,
        out: &mut Vec<Candidate>,
    ) {
        let mut neighbours = Vec::new();
        for i in range {
            if self.prefetch_ahead {
                prefetch_sweep(&self.adj, &self.faces, &vertex_at, i, |c| self.prefetch_vertex(c as usize));
            }
            if let Some(v) = vertex_at(i) {
                self.edges_above(v as u32, &mut neighbours, |c| out.push(c));
            }
        }
    }

    /// The candidates of the edges from `v` to its neighbours above it, to `push` (none for a
    /// locked or removed `v`); `neighbours` is scratch.
    #[inline]
    fn edges_above(&self, v: u32, neighbours: &mut Vec<u32>, push: impl FnMut(Candidate)) {
        let record = &self.verts[v as usize];
        if record.locked || !self.vertex_alive[v as usize] {
            return;
        }
        let fan = self.adj.faces_of(v as usize);
        let n = if self.fresh && record.first_above != UNKNOWN_FAN {
            listed_above(&self.faces, fan, v, record.first_above, neighbours)
        } else {
            neighbours_above(&self.faces, fan, v, neighbours)
        };
        self.candidates_to(v, &neighbours[..n], push);
    }

    /// Prefetches the data of `members` and their faces' corners, which the collapses in
    /// their cell are about to read, in a sweep of independent loads.
    fn warm_up(&self, members: &[u32]) {
        for i in 0..members.len() {
            prefetch_sweep(&self.adj, &self.faces, in_list(members), i, |c| self.prefetch_vertex(c as usize));
        }
    }

    /// The next local round's threshold: the [`ROUND_QUANTILE`] quantile of the keys of the
    /// candidates around a regular sample of the vertices (about [`SAMPLE_VERTICES`] of the
    /// full mesh's, fewer as the mesh shrinks); `None` when the sample has none.
    fn round_threshold(&self) -> Option<u32> {
        let n = self.verts.len();
        let mut keys = Vec::new();
        let mut neighbours = Vec::new();
        for v in (0..n).step_by((n / SAMPLE_VERTICES).max(1)) {
            self.edges_above(v as u32, &mut neighbours, |c| keys.push(c.key()));
        }
        let k = ((keys.len().checked_sub(1)?) as f64 * ROUND_QUANTILE) as usize;
        Some(*keys.select_nth_unstable(k).1)
    }

    /// Prefetches the surroundings of the candidates that the queue will probably hand out
    /// next, one level of their chain of dependent loads per collapse (see [`Lookahead`]),
    /// so that it arrives while this collapse is made. Nothing on a mesh below
    /// [`PREFETCH_FROM`].
    #[inline]
    fn prefetch_upcoming(&self, queue: &Queue, lookahead: &mut Lookahead) {
        if !self.prefetch_ahead {
            return;
        }
        let mut next = [Candidate::new(0.0, 0, 0, 0); AHEAD];
        let n = queue.upcoming(&mut next);
        let before = *lookahead;
        lookahead.n = n;
        for (k, c) in next[..n].iter().enumerate() {
            let level = before.level_of(c).map_or(0, |l| (l + 1).min(3));
            lookahead.ahead[k] = (*c, level);
            self.prefetch_level(c.a(), c.b(), level);
        }
    }

    /// Prefetches both cache lines of `v`'s record and its slot.
    #[inline]
    fn prefetch_vertex(&self, v: usize) {
        prefetch(&self.verts[v].q);
        prefetch(&self.verts[v].pos);
        self.adj.prefetch_slot(v);
    }

    /// Level `level` of the loads of a collapse of `(a, b)`: 0 the endpoints' slots and
    /// records, 1 their face lists (reading the slots), 2 their faces (reading the lists), 3
    /// the records and slots of the corners after each endpoint (reading the faces).
    #[inline]
    fn prefetch_level(&self, a: u32, b: u32, level: u8) {
        const MAX: usize = 16;
        for v in [a, b] {
            let vi = v as usize;
            match level {
                0 => self.prefetch_vertex(vi),
                1 => self.adj.prefetch_faces(vi),
                2 => {
                    for &fi in self.adj.faces_of(vi).iter().take(MAX) {
                        prefetch(&self.faces[fi as usize]);
                    }
                }
                _ => {
                    for &fi in self.adj.faces_of(vi).iter().take(MAX) {
                        self.prefetch_vertex(around(self.faces[fi as usize], v).1.0 as usize);
                    }
                }
            }
        }
    }

    /// Loads everything a collapse of `(a, b)` reads, in loops of independent loads, so that
    /// their cache misses overlap instead of being paid one at a time by the guards, the
    /// collapse and the re-queueing: both cache lines of every vertex record around the edge
    /// (marks and positions in one, most of the quadric in the other), their version stamps
    /// (for the new candidates), the face lists of the corners of the faces on the edge and
    /// the endpoints' positions in the input's units.
    ///
    /// The loads go level by level (the faces of both fans, then per face one corner and one
    /// list), with no branch on loaded data: a loop over all three corners of each face with a
    /// test for the faces on the edge was too long for the core's reorder window to keep the
    /// later faces' misses in flight, and each mispredicted test on a missing face serialised
    /// the faces after it. The corner after `v` in each of `v`'s faces is each neighbour once
    /// (all but one on a boundary). Timed on igea-loop-1m: 0.49-0.56 s against 0.57-0.60 s
    /// for the old loop (both with the stamps next to the slots, see `Adjacency::version`,
    /// which took the touch from 0.66 to 0.55 s and the pops from 0.21 to 0.26 s).
    #[inline]
    fn touch_surroundings(&self, a: u32, b: u32) {
        /// Longer fans are touched in part (this is only a warm-up).
        const MAX: usize = 16;
        let (ai, bi) = (a as usize, b as usize);
        let mut touch = self.out[ai][0] + self.out[bi][0];
        let mut stamps = 0u32;
        let (fa, fb) = (self.adj.faces_of(ai), self.adj.faces_of(bi));
        let (fa, fb) = (&fa[..fa.len().min(MAX)], &fb[..fb.len().min(MAX)]);
        let mut corners = [[0u32; 3]; 2 * MAX];
        let (ca, cb) = corners.split_at_mut(fa.len());
        for (slot, &fi) in ca.iter_mut().zip(fa) {
            *slot = self.faces[fi as usize];
        }
        for (slot, &fi) in cb.iter_mut().zip(fb) {
            *slot = self.faces[fi as usize];
        }
        for (fan, v, other) in [(&ca[..], a, b), (&cb[..fb.len()], b, a)] {
            for f in fan {
                let (next, third) = around(*f, v).1;
                let w = &self.verts[next as usize];
                touch += w.q.m[0] + w.pos[0];
                stamps = stamps.wrapping_add(self.adj.version(next as usize));
                // The faces on the edge are deleted from their third corner's list; any other
                // face reads `v`'s own list again.
                let t = if third == other { next } else { v };
                let t = if next == other { third } else { t };
                stamps = stamps.wrapping_add(self.adj.faces_of(t as usize).first().copied().unwrap_or(0));
            }
        }
        std::hint::black_box((touch, stamps));
    }

    /// Collapses `removed` into `kept` at the plan's position, records it, and returns the
    /// number of faces deleted.
    fn collapse(&mut self, kept: u32, removed: u32, plan: &Plan, history: &mut History) -> usize {
        let (ki, ri) = (kept as usize, removed as usize);
        self.fresh = false;
        self.fan.clear();
        self.fan.extend_from_slice(self.adj.faces_of(ri));
        self.removed_faces.clear();
        self.renamed.clear();
        // Arithmetic rather than searches with an early exit (see `branch_free`): `removed` is
        // a corner of each face of its fan (the lists are exact), and the faces on the edge
        // hold `kept` and `removed` once each, so their third corner is what the XOR of the
        // three leaves.
        for &fi in &self.fan {
            let f = self.faces[fi as usize];
            if holds(f, kept) {
                self.removed_faces.push(RemovedFace { face: fi, corners: f });
            } else {
                let k = corner_of(f, removed);
                self.faces[fi as usize][k] = kept;
                self.renamed.push(fi * 3 + k as u32);
            }
        }
        for r in &self.removed_faces {
            self.face_alive[r.face as usize] = false;
            let [c0, c1, c2] = r.corners;
            self.adj.remove((c0 ^ c1 ^ c2 ^ kept ^ removed) as usize, r.face);
        }
        // The lists are exact, so the faces to drop from the two fans are the ones just
        // deleted (two, one on a boundary): a search of those instead of a random read of
        // `face_alive` per face, and no counting pass.
        self.gone.clear();
        self.gone.extend(self.removed_faces.iter().map(|r| r.face));
        self.adj.merge(ki, ri, &self.gone);

        let (a, b) = if kept < removed { (ki, ri) } else { (ri, ki) };
        let new_out = match plan.placement {
            Placement::A => self.out[a],
            Placement::B => self.out[b],
            Placement::Mid => scale(add(self.out[a], self.out[b]), 0.5),
            Placement::Optimal(p) => self.frame.to_input(p),
        };
        let error = if plan.quadric.weight > 0.0 { plan.cost / plan.quadric.weight } else { 0.0 };
        let record = Collapse {
            kept,
            removed,
            kept_before: self.out[ki],
            removed_position: self.out[ri],
            kept_after: new_out,
            error,
        };
        history.push(record, &self.removed_faces, &self.renamed);
        self.out[ki] = new_out;
        self.verts[ki].pos = plan.position;
        self.verts[ki].q = plan.quadric;
        self.verts[ki].boundary |= self.verts[ri].boundary;
        self.vertex_alive[ri] = false;
        self.adj.bump_version(ki);
        self.adj.bump_version(ri);
        self.removed_faces.len()
    }

    /// Queues the edges around `v` afresh (their costs changed with `v`'s quadric and position).
    /// The candidates go to `push`.
    fn requeue_around(&mut self, v: u32, push: impl FnMut(Candidate)) {
        // The distinct neighbours in fan order (of first appearance), deduplicated by marks in
        // the vertex records, which `candidate` reads next anyway, instead of a linear search
        // over the neighbours found so far (re-queueing 0.31 -> 0.27 s on igea-loop-1m).
        // Without a branch on whether a corner was seen before (see `branch_free`).
        self.marks.clear(&mut self.verts);
        let mut fresh = Compact::new(&mut self.neighbours, 3 * self.adj.degree(v as usize));
        for &fi in self.adj.faces_of(v as usize) {
            for &u in &self.faces[fi as usize] {
                fresh.push(u, (u != v) & self.marks.insert(&mut self.verts, u));
            }
        }
        let n = fresh.len();
        self.candidates_to(v, &self.neighbours[..n], push);
    }

    /// Fits the surviving vertices to the input surface (see the `polish` module) and writes
    /// the new positions into their last collapse records; returns how many moved.
    fn polish(&mut self, mesh: &TriMesh, params: &Params, history: &mut History) -> usize {
        if history.is_empty() {
            return 0;
        }
        let n = self.verts.len();
        let frame = self.frame;
        let to_frame = move |p: Vec3| frame.to_frame(p);
        // Backwards through the history: the first record keeping a vertex is its last, and
        // a removed vertex goes where its keeper goes in the end.
        let mut coarse_of: Vec<u32> = (0..n as u32).collect();
        let mut last = vec![u32::MAX; n];
        for (i, c) in history.collapses().iter().enumerate().rev() {
            coarse_of[c.removed as usize] = coarse_of[c.kept as usize];
            if last[c.kept as usize] == u32::MAX {
                last[c.kept as usize] = i as u32;
            }
        }
        let (adj, verts) = (&self.adj, &self.verts);
        let faces_of = |v: usize| adj.faces_of(v);
        let movable = |v: usize| last[v] != u32::MAX && !verts[v].locked && !verts[v].pinned;
        let position = |v: usize| verts[v].pos;
        let input = crate::polish::Input {
            full: mesh.positions(),
            to_frame: &to_frame,
            full_faces: mesh.faces(),
            coarse_of: &coarse_of,
            faces: &self.faces,
            vertex_alive: &self.vertex_alive,
            faces_of: &faces_of,
            movable: &movable,
            position: &position,
            check: FaceCheck {
                cos_max_turn: crate::polish::MAX_TURN_DEG.to_radians().cos(),
                min_quality: params.min_quality,
            },
        };
        let moved = crate::polish::polish(&input);
        for &(v, p) in &moved {
            let (v, pos) = (v as usize, p.map(to_grid));
            let out = self.frame.to_input(pos);
            self.verts[v].pos = pos;
            self.out[v] = out;
            history.set_kept_after(last[v] as usize, out);
        }
        moved.len()
    }

    /// The surviving vertices and faces in increasing full index.
    fn coarse_mesh(&self) -> TriMesh {
        // Surviving faces only name surviving vertices, and every position is finite (input
        // positions, midpoints of them, or checked minimisers mapped back).
        cubist_mesh::history::compact_level(&self.out, &self.vertex_alive, &self.faces, &self.face_alive)
    }
}

/// The distinct neighbours of `v` above `v` (`fan` its faces), into `out`, in fan order (of
/// first appearance); returns how many.
#[inline]
fn neighbours_above(faces: &[[u32; 3]], fan: &[u32], v: u32, out: &mut Vec<u32>) -> usize {
    out.clear();
    for &fi in fan {
        for &u in &faces[fi as usize] {
            // A fan has a handful of neighbours, half of them above `v`: a linear search beats
            // marking them.
            if u > v && !out.contains(&u) {
                out.push(u);
            }
        }
    }
    out.len()
}

/// [`neighbours_above`] for a vertex whose fan is still the closed disk that the set-up
/// analysed, from its mask (see [`Vertex::first_above`]): into the first places of `out`, the
/// same neighbours in the same order, without the search; returns how many. Per face,
/// branch-free: its corners other than `v` in storage order, each kept if its bit is set.
/// The search's tests (`u > v`, seen before) follow the order of the numbering and of the
/// corners, and were mispredicted about half the time: `neighbours_above` took 4 % of the
/// samples on rocker-arm at 1 %.
#[inline]
fn listed_above(faces: &[[u32; 3]], fan: &[u32], v: u32, mask: u32, out: &mut Vec<u32>) -> usize {
    let mut list = Compact::new(out, 2 * fan.len());
    for (i, &fi) in fan.iter().enumerate() {
        let f = faces[fi as usize];
        list.push(select(f[0] != v, f[0], f[1]), mask >> (2 * i) & 1 != 0);
        list.push(select(f[2] != v, f[2], f[1]), mask >> (2 * i + 1) & 1 != 0);
    }
    list.len()
}

/// Prefetching for a sweep over a sequence of vertices (`vertex_at(k)`, the `k`-th, `None`
/// past the end) that reads, at each vertex, its faces and data of their corners: at the
/// `i`-th vertex the faces of the `i + 16`-th are prefetched, and `corner` is called on the
/// corners of the faces of the `i + 8`-th, whose faces were prefetched eight vertices
/// earlier. The lists themselves come in order (the vertices are increasing), which the
/// hardware prefetcher follows; the faces and corners of a scan's vertices are scattered.
#[inline]
fn prefetch_sweep(
    adj: &Adjacency,
    faces: &[[u32; 3]],
    vertex_at: impl Fn(usize) -> Option<usize>,
    i: usize,
    mut corner: impl FnMut(u32),
) {
    const NEAR: usize = 8;
    prefetch_faces_ahead(adj, faces, &vertex_at, i);
    if let Some(v) = vertex_at(i + NEAR) {
        for &fi in adj.faces_of(v) {
            for &c in &faces[fi as usize] {
                corner(c);
            }
        }
    }
}

/// The first stage of [`prefetch_sweep`] alone, for a sweep that reads only the faces: at the
/// `i`-th vertex, prefetches the faces of the `i + 16`-th.
#[inline]
fn prefetch_faces_ahead(
    adj: &Adjacency,
    faces: &[[u32; 3]],
    vertex_at: impl Fn(usize) -> Option<usize>,
    i: usize,
) {
    const FAR: usize = 16;
    if let Some(v) = vertex_at(i + FAR) {
        for &fi in adj.faces_of(v) {
            prefetch(&faces[fi as usize]);
        }
    }
}

/// The `k`-th vertex of a sweep over all `n` in order, for [`prefetch_sweep`].
#[inline]
fn in_order(n: usize) -> impl Fn(usize) -> Option<usize> {
    move |k| (k < n).then_some(k)
}

/// The `k`-th vertex of a sweep over `members`, for [`prefetch_sweep`].
#[inline]
fn in_list(members: &[u32]) -> impl Fn(usize) -> Option<usize> + '_ {
    |k| members.get(k).map(|&v| v as usize)
}

/// The area-weighted plane quadric of a face [GH97, section 6.2]; `None` for a degenerate face.
#[inline]
fn face_quadric([p0, p1, p2]: [Vec3; 3]) -> Option<Quadric> {
    let twice = cross(sub(p1, p0), sub(p2, p0));
    let nrm = normalized(twice)?;
    Some(Quadric::plane(nrm, -dot(nrm, p0), 0.5 * dot(twice, twice).sqrt()))
}

/// Scratch for the analysis of one vertex's fan.
#[derive(Debug, Default)]
struct Fan {
    /// `(neighbour, faces on the edge, first face's position in the fan)`.
    edges: Vec<(u32, u32, u32)>,
    /// Union-find over the fan's faces, joined across shared edges.
    uf: Vec<u32>,
}

impl Fan {
    /// Counts the faces on each edge of `v` (`fan` = its faces) and whether they form one
    /// edge-connected fan (union-find over the faces, joined across shared edges); returns
    /// (manifold: no edge with more than two faces and one fan, boundary: an edge with one
    /// face). The set-up tries [`closed_disk`] first.
    fn analyse(&mut self, v: usize, fan: &[u32], faces: &[[u32; 3]]) -> (bool, bool) {
        self.edges.clear();
        self.uf.clear();
        self.uf.extend(0..fan.len() as u32);
        let mut unions = 0;
        for (li, &fi) in fan.iter().enumerate() {
            for &u in &faces[fi as usize] {
                if u as usize == v {
                    continue;
                }
                match self.edges.iter_mut().find(|e| e.0 == u) {
                    Some(e) => {
                        e.1 += 1;
                        if e.1 == 2 && union(&mut self.uf, e.2, li as u32) {
                            unions += 1;
                        }
                    }
                    None => self.edges.push((u, 1, li as u32)),
                }
            }
        }
        let non_manifold_edge = self.edges.iter().any(|e| e.1 > 2);
        let boundary = self.edges.iter().any(|e| e.1 == 1);
        (fan.is_empty() || (!non_manifold_edge && fan.len() - unions == 1), boundary)
    }
}

/// Whether `fan` (the faces around `v`) is one consistently oriented closed disk: each face
/// `(v, n, p)` (corners after and before `v`) is followed across its edge `(v, p)` by the face
/// whose `n` is `p`, and these steps go once around all the faces. Then every edge of `v` has
/// two faces and the fan is edge-connected, so [`Fan::analyse`] would find it manifold and
/// not on a boundary. It is the common case, and this test skips the edge counting and the
/// union-find: the fan analysis went from 140 to 80 million instructions on igea.ply (every
/// vertex there is interior), about 0.02 s of the set-up on igea-loop-1m.
///
/// For a closed disk, returns the corners that [`neighbours_above`] lists (the mask of
/// [`Vertex::first_above`]): the walk gives each neighbour's two faces, the one before it and
/// the one after it around `v`, and the earlier of the two in the list is where the search
/// would meet it first.
fn closed_disk(v: u32, fan: &[u32], faces: &[[u32; 3]]) -> Option<u32> {
    // Larger fans take the general path.
    const MAX: usize = MASKED_FAN_MAX;
    let k = fan.len();
    if !(3..=MAX).contains(&k) {
        return None;
    }
    let (mut next, mut prev, mut middle) = ([0u32; MAX], [0u32; MAX], [false; MAX]);
    for (i, &fi) in fan.iter().enumerate() {
        let f = faces[fi as usize];
        let (holds_v, after_before) = around(f, v);
        if !holds_v {
            return None;
        }
        (next[i], prev[i]) = after_before;
        middle[i] = f[1] == v;
    }
    // `where_next(x)`: the faces whose `n` is `x`, as a bit mask, all `k` compared at once in
    // two vectors of eight lanes (a search with an early exit per step was most of this
    // test's time: its exit, where `x` sits in the fan, is a guess for the branch predictor).
    const _: () = assert!(MASKED_FAN_MAX == 16);
    let lanes = [0, 8].map(|at| u32x8::new(std::array::from_fn(|i| next[at + i])));
    let faces_mask = (1u32 << k) - 1;
    let where_next = |x: u32| {
        let x = u32x8::splat(x);
        (lanes[0].simd_eq(x).to_bitmask() | lanes[1].simd_eq(x).to_bitmask() << 8) & faces_mask
    };
    // Distinct `n` make the step a function. A walk that first comes back to face 0 after `k`
    // steps then went once around every face, so the `p` are the `n` in another order.
    if (0..k).any(|i| where_next(next[i]) != 1 << i) {
        return None;
    }
    // `after[i]`: the face that follows face `i`, across the edge to `prev[i]`; a face with
    // none (a boundary edge) ends the test. Each is found on its own, so the compares of all
    // `k` overlap; the walk then follows the table, one byte load a step (it found each next
    // face by a compare of the lanes before, a chain of `k` compares, each waiting on the
    // last: the test was 7 % of rocker-arm's time at 1 % for 3 % of its instructions).
    let mut after = [0u8; MAX];
    let mut all_found = true;
    for i in 0..k {
        let found = where_next(prev[i]);
        all_found &= found != 0;
        after[i] = found.trailing_zeros() as u8;
    }
    if !all_found {
        return None;
    }
    let mut at = 0;
    for step in 1..=k {
        at = after[at] as usize;
        if at == 0 {
            return (step == k).then(|| first_above(v, &next[..k], &prev[..k], &middle[..k], &after[..k]));
        }
    }
    None
}

/// The mask of [`Vertex::first_above`] for a closed disk around `v` (see [`closed_disk`]):
/// face `i`'s neighbour `next[i]` is also in the face before it, `prev[i]` in the face after
/// it (`after[i]`); each is listed at face `i` when that other face comes later in the list
/// and the neighbour is above `v`. In storage order the corner after `v` comes first, unless
/// `v` is the face's middle corner.
fn first_above(v: u32, next: &[u32], prev: &[u32], middle: &[bool], after: &[u8]) -> u32 {
    let mut before = [0u8; MASKED_FAN_MAX];
    for (i, &j) in after.iter().enumerate() {
        before[j as usize] = i as u8;
    }
    let mut mask = 0;
    for i in 0..next.len() {
        // Without branches: which neighbour is listed first depends on the face's storage
        // order, which the predictor cannot learn.
        let next_here = (before[i] as usize > i) & (next[i] > v);
        let prev_here = (after[i] as usize > i) & (prev[i] > v);
        let m = middle[i];
        let (first, second) = ((m & prev_here) | (!m & next_here), (m & next_here) | (!m & prev_here));
        mask |= (first as u32) << (2 * i) | (second as u32) << (2 * i + 1);
    }
    mask
}

/// The corners after and before `v` in face `f` (in its orientation), found without a
/// branch on the face's data, and whether `f` holds `v` at all (if not, the pair is
/// meaningless).
#[inline]
fn around(f: [u32; 3], v: u32) -> (bool, (u32, u32)) {
    // `at` is 3 only for a face holding `v` twice, which no face list holds; the tables give
    // what `(at + 1) % 3` and `(at + 2) % 3` would, without the two remainders.
    const NEXT: [usize; 4] = [1, 2, 0, 1];
    const PREV: [usize; 4] = [2, 0, 1, 2];
    let at = corner_of(f, v);
    (f[at.min(2)] == v, (f[NEXT[at]], f[PREV[at]]))
}

/// Union of two local fan faces; whether they were apart.
fn union(parent: &mut [u32], a: u32, b: u32) -> bool {
    let find = |p: &mut [u32], mut x: u32| {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    };
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra == rb {
        return false;
    }
    let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
    parent[hi as usize] = lo;
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use cubist_mesh::shapes;

    #[test]
    fn to_grid_rounds_as_f64_round() {
        for &y in &[
            0.0,
            -0.0,
            0.3,
            -0.3,
            0.5,
            -0.5,
            1.5,
            -2.5,
            2.4999999,
            7.0,
            -7.75,
            1e12 + 0.5,
            3e15,
            -4.7e15,
            1e300,
        ] {
            let x = y * FRAME_GRID;
            let want = (x / FRAME_GRID).round() * FRAME_GRID;
            assert_eq!(to_grid(x).to_bits(), want.to_bits(), "{y}");
        }
        assert!(to_grid(f64::NAN).is_nan());
    }

    /// Mean distance from `full`'s vertices to the nearest face of `coarse` (brute force).
    fn mean_distance(full: &TriMesh, coarse: &TriMesh) -> f64 {
        let tris: Vec<[Vec3; 3]> = (0..coarse.n_faces()).map(|f| coarse.face_positions(f)).collect();
        let nearest = |p: Vec3| {
            tris.iter().map(|&t| crate::closest::closest_on_triangle(p, t).0).fold(f64::INFINITY, f64::min)
        };
        full.positions().iter().map(|&p| nearest(p).sqrt()).sum::<f64>() / full.n_vertices() as f64
    }

    #[test]
    fn local_rounds_replay_exactly_repeat_at_any_thread_count_and_scale_and_stay_close() {
        // Small cells, so that the 10,242-vertex pebble is cut into 40 of them.
        let local = Local { min_vertices: 0, cell_vertices: 256 };
        let mesh = shapes::pebble(5);
        let params = Params::to_faces(400);
        let run = |mesh: &TriMesh, local| decimate_with(mesh, &params, local, &mut |_, _| {}).unwrap();
        let out = run(&mesh, local);
        let r = &out.report;
        assert!(r.local_rounds >= 2, "{r:?}");
        assert_eq!(r.stop, StopReason::TargetReached);
        assert!(r.faces <= 400 && r.faces >= 398, "{r:?}");
        let topology = cubist_mesh::Topology::new(&out.coarse);
        assert_eq!(topology.non_manifold_edges, 0);
        assert_eq!(topology.boundary_edges, 0);
        assert_eq!(topology.components.len(), 1);
        assert_eq!(topology.components[0].euler_characteristic, 2);
        assert_eq!(out.history.coarse_mesh(&mesh).unwrap(), out.coarse);
        assert_eq!(out.history.full_mesh(&out.coarse).unwrap(), mesh);

        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let again = pool.install(|| run(&mesh, local));
            assert_eq!(again.history, out.history, "{threads} threads");
            assert_eq!(again.coarse, out.coarse, "{threads} threads");
        }
        let small = mesh.with_positions(mesh.positions().iter().map(|&p| scale(p, 1e-3)).collect()).unwrap();
        let pairs = |h: &History| h.collapses().iter().map(|c| (c.kept, c.removed)).collect::<Vec<_>>();
        assert_eq!(pairs(&run(&small, local).history), pairs(&out.history));

        // As close to the input as the exact greedy order, within a few percent.
        let exact = run(&mesh, Local::NEVER);
        assert_eq!(exact.report.local_rounds, 0);
        let (d_local, d_exact) = (mean_distance(&mesh, &out.coarse), mean_distance(&mesh, &exact.coarse));
        eprintln!("local rounds {d_local:.3e}, exact greedy {d_exact:.3e}, {} rounds", r.local_rounds);
        assert!(d_local < 1.05 * d_exact, "local rounds {d_local:.3e}, exact greedy {d_exact:.3e}");
    }

    #[test]
    fn closed_disk_test_agrees_with_the_general_analysis() {
        let mesh = shapes::icosphere(2);
        // Renumbered by a stride coprime with the count, so that the neighbours above a vertex
        // fall anywhere in its fan.
        let n = mesh.n_vertices() as u32;
        assert_eq!(n % 7, 1);
        let all: Vec<[u32; 3]> = mesh.faces().iter().map(|f| f.map(|v| v * 7 % n)).collect();
        // The closed sphere, the sphere with a hole, and with one face turned over.
        let mut holed = all.clone();
        holed.remove(7);
        let mut flipped = all.clone();
        flipped[3].swap(0, 1);
        for faces in [all, holed, flipped] {
            let adj = Adjacency::new(mesh.n_vertices(), &faces, |_| false);
            let mut fan = Fan::default();
            let mut closed = 0;
            let (mut searched, mut listed) = (Vec::new(), Vec::new());
            for v in 0..mesh.n_vertices() {
                let general = fan.analyse(v, adj.faces_of(v), &faces);
                if let Some(mask) = closed_disk(v as u32, adj.faces_of(v), &faces) {
                    assert_eq!(general, (true, false), "vertex {v}");
                    closed += 1;
                    // The mask lists what the search finds, in the same order.
                    let a = neighbours_above(&faces, adj.faces_of(v), v as u32, &mut searched);
                    let b = listed_above(&faces, adj.faces_of(v), v as u32, mask, &mut listed);
                    assert_eq!(&searched[..a], &listed[..b], "vertex {v}");
                }
            }
            assert!(closed > mesh.n_vertices() / 2);
        }
        // Fans of vertex 0 that go around but are not one disk: two disks sharing the vertex
        // (a bowtie), and a disk whose faces repeat a neighbour (`n` = 1 twice, an edge with
        // four faces).
        let bowtie = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [0, 4, 5], [0, 5, 6], [0, 6, 4]];
        let repeated = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [0, 1, 4], [0, 4, 1]];
        let disk = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]];
        for (faces, closed) in [(&bowtie[..], false), (&repeated[..], false), (&disk[..], true)] {
            let fan: Vec<u32> = (0..faces.len() as u32).collect();
            assert_eq!(closed_disk(0, &fan, faces).is_some(), closed, "{faces:?}");
            let (manifold, boundary) = Fan::default().analyse(0, &fan, faces);
            assert_eq!(manifold && !boundary, closed, "{faces:?}");
        }
    }
}

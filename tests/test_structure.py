"""Eigenlanes, eq. 5 and select_diverse."""

import itertools

import numpy as np
import pytest

from hdlane.core.errors import InputError
from hdlane.selection.core_set import METHODS, objective, select_diverse
from hdlane.structure.distance import BlockedMatrix, SceneLanes, auto_kappa, scene_distance_rows, write_distance_block
from hdlane.structure.eigenlanes import fill_lane, fit_eigenlanes


def test_fill_lane_extrapolates_straight_lanes_exactly_and_rejects_short_ones():
    x = 100 + 2.5 * np.arange(50.0)
    partial = x.copy()
    partial[:10] = np.nan
    partial[40:] = np.nan
    partial[20:24] = np.nan
    filled, reason = fill_lane(partial, 13)
    assert reason == ""
    np.testing.assert_allclose(filled, x, atol=1e-9)
    short = np.full(50, np.nan)
    short[:5] = 1.0
    assert fill_lane(short, 13) == (None, "too short (5 visible rows < 13)")


def test_svd_reconstruction_error_is_small_for_smooth_lanes():
    rng = np.random.default_rng(0)
    y = np.linspace(0, 1, 50)
    lanes = np.stack([rng.uniform(0, 1) + rng.uniform(-1, 1) * y + rng.uniform(-0.5, 0.5) * y ** 2 for _ in range(400)])
    basis = fit_eigenlanes(lanes, 4, False, np.arange(50), 384)
    recon = basis.reconstruct(basis.coefficients(lanes))
    assert np.abs(recon - lanes).max() * 383 < 0.5  # under half a pixel at 384 px
    np.testing.assert_allclose(basis.basis.T @ basis.basis, np.eye(4), atol=1e-9)
    # Coefficient distance equals the distance of the rank-M reconstructions (orthonormal basis).
    c = basis.coefficients(lanes[:2])
    assert np.linalg.norm(c[0] - c[1]) == pytest.approx(np.linalg.norm(recon[0] - recon[1]), rel=1e-9)


def _scenes(*masks):
    rank = 2
    coeffs = np.zeros((len(masks), 4, rank), np.float32)
    valid = np.zeros((len(masks), 4), bool)
    for i, lanes in enumerate(masks):
        for k, c in enumerate(lanes):
            coeffs[i, k, 0] = c
            valid[i, k] = True
    return SceneLanes([f"m{i}" for i in range(len(masks))], coeffs, valid)


def test_eq5_on_hand_made_masks():
    kappa = 2.0
    scenes = _scenes([0.0, 3.0], [0.0, 3.2, 10.0], [0.5, 0.6], [], [0.0, 3.0])
    d = scene_distance_rows(scenes, slice(0, 5), kappa)
    # m0 (2 lanes) vs m1 (3 lanes): m0's lanes to their nearest in m1: 0 + 0.2, plus one missing lane.
    assert d[0, 1] == pytest.approx(0.2 + kappa, abs=1e-5)
    # Equal counts, directions differ: m0 -> m2 = 0.5 + 2.4, m2 -> m0 = 0.5 + 0.6; the mean is used.
    assert d[0, 2] == pytest.approx(0.5 * (2.9 + 1.1), abs=1e-5)
    assert d[0, 3] == pytest.approx(2 * kappa) and d[1, 3] == pytest.approx(3 * kappa)  # kappa per missing lane
    assert d[0, 4] == 0 and d[3, 3] == 0  # identical masks
    np.testing.assert_allclose(d, d.T, atol=1e-6)


def test_blocks_add_up_to_the_full_table(tmp_path, monkeypatch):
    rng = np.random.default_rng(1)
    masks = [list(rng.normal(0, 1, rng.integers(1, 5))) for _ in range(37)]
    scenes = _scenes(*masks)
    full = scene_distance_rows(scenes, slice(0, 37), 1.5)
    import hdlane.structure.distance as structure

    monkeypatch.setattr(structure, "load_scene_lanes", lambda a, b: (scenes, []))
    paths = [tmp_path / f"b{b}.parquet" for b in range(3)]
    for b, path in enumerate(paths):
        write_distance_block("e", "f", 1.5, 3, b, path)
    matrix = BlockedMatrix(paths)
    assert matrix.n == 37 and matrix.frame_ids == scenes.frame_ids
    np.testing.assert_allclose(np.stack([matrix.row(i) for i in range(37)]), full, atol=1e-6)
    i, j = matrix.farthest_pair()
    assert full[i, j] == pytest.approx(full.max())


def test_auto_kappa_is_a_high_percentile_of_lane_distances():
    scenes = _scenes(*[[float(v)] for v in range(100)])
    k = auto_kappa(scenes, seed=0)
    assert 72 < k < 84  # |a - b| of two uniform draws on 0..99: the 95th percentile is 100 (1 - sqrt(.05)) = 77.6


def _random_metric(rng, n, dim=3):
    p = rng.normal(size=(n, dim))
    return np.linalg.norm(p[:, None] - p[None], axis=-1)


def test_k2_equals_the_brute_force_optimum():
    rng = np.random.default_rng(2)
    for _ in range(20):
        d = _random_metric(rng, 12)
        best = max(itertools.combinations(range(12), 2), key=lambda c: d[c[0], c[1]])
        for method in ("greedy", "greedy_swap"):
            assert sorted(select_diverse(d, 2, method=method)) == sorted(best)


def test_swap_is_never_worse_than_greedy_and_near_the_optimum():
    rng = np.random.default_rng(3)
    for _ in range(15):
        d = _random_metric(rng, 14)
        g = objective_of(d, select_diverse(d, 5, method="greedy"))
        s = objective_of(d, select_diverse(d, 5, method="greedy_swap"))
        opt = max(objective_of(d, c) for c in itertools.combinations(range(14), 5))
        assert s >= g - 1e-9 and s <= opt + 1e-9
        assert s >= 0.95 * opt


def objective_of(d, chosen):
    idx = np.asarray(chosen)
    return d[np.ix_(idx, idx)].sum() / 2


@pytest.mark.parametrize("method", METHODS)
def test_every_method_returns_k_distinct_items(method):
    d = _random_metric(np.random.default_rng(4), 30)
    chosen = select_diverse(d, 10, method=method, seed=1)
    assert len(chosen) == 10 == len(set(chosen))
    assert all(0 <= c < 30 for c in chosen)


def test_ties_are_broken_by_lowest_index():
    d = np.ones((6, 6)) - np.eye(6)
    assert select_diverse(d, 4, method="greedy") == [0, 1, 2, 3]
    assert select_diverse(d, 4, method="greedy_swap") == [0, 1, 2, 3]
    assert objective_of(d, [0, 1, 2, 3]) == 6


def test_similarity_is_turned_into_distance():
    d = _random_metric(np.random.default_rng(5), 20)
    sim = 1 - d / d.max()
    assert select_diverse(sim, 6, kind="similarity") == select_diverse(d / d.max(), 6)


def test_greedy_gains_and_kcenter_rule():
    d = _random_metric(np.random.default_rng(6), 25)
    chosen, gains = select_diverse(d, 6, method="greedy", return_gains=True)
    for n, (c, g) in enumerate(zip(chosen, gains)):
        assert g == pytest.approx(d[c, chosen[:n]].sum())
    assert sum(gains) == pytest.approx(objective(DenseLike(d), chosen))
    kc = select_diverse(d, 6, method="kcenter")
    for n in range(1, 6):
        rest = [v for v in range(25) if v not in kc[:n]]
        nearest = d[np.ix_(rest, kc[:n])].min(axis=1)
        assert d[kc[n], kc[:n]].min() == pytest.approx(nearest.max())


class DenseLike:
    def __init__(self, m):
        self.m, self.n = m, len(m)

    def row(self, i):
        return self.m[i]


def test_literal_variant_ranks_by_distance_to_the_rest():
    d = _random_metric(np.random.default_rng(7), 15)
    chosen = select_diverse(d, 5, method="literal")
    rest_scores = d.sum(1) - d[chosen[0]] - d[chosen[1]]
    picked = chosen[2:]
    others = [v for v in range(15) if v not in chosen]
    assert min(rest_scores[picked]) >= max(rest_scores[others])


def test_k_larger_than_n_is_a_clear_error():
    with pytest.raises(InputError, match="larger than the number of candidates"):
        select_diverse(np.zeros((3, 3)), 4)
    with pytest.raises(InputError, match="must be square"):
        select_diverse(np.zeros((3, 4)), 2)


def test_manifest_is_byte_identical_across_reruns(tmp_path, monkeypatch):
    import hdlane.structure.distance as structure
    from hdlane.structure.scene_set import select_scenes

    rng = np.random.default_rng(8)
    scenes = _scenes(*[list(rng.normal(0, 1, rng.integers(1, 5))) for _ in range(40)])
    monkeypatch.setattr(structure, "load_scene_lanes", lambda a, b: (scenes, []))
    write_distance_block("e", "f", "auto", 1, 0, tmp_path / "block.parquet")
    for run in ("a", "b"):
        select_scenes([tmp_path / "block.parquet"], 7, "greedy_swap", 0, tmp_path / f"{run}.parquet", tmp_path / f"{run}.csv",
                      {"rank": 2})
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    with pytest.raises(InputError, match="K_scene"):
        select_scenes([tmp_path / "block.parquet"], 41, "greedy", 0, tmp_path / "c.parquet", tmp_path / "c.csv", {})
    assert not (tmp_path / "c.parquet").exists()


def _random_scenes(n, seed=0, rank=4):
    rng = np.random.default_rng(seed)
    coeffs = np.zeros((n, 4, rank), np.float32)
    valid = np.zeros((n, 4), bool)
    for i in range(n):
        m = rng.choice([0, 1, 2, 3, 4], p=[0.02, 0.08, 0.2, 0.35, 0.35])
        centre = rng.normal(0, [1.0, 0.3, 0.1, 0.05][:rank])
        for k in range(m):
            coeffs[i, k] = centre + rng.normal(0, 0.3, rank) + np.array([k * 0.8 - 1.2] + [0] * (rank - 1))
            valid[i, k] = True
    return SceneLanes([f"s{i:05d}" for i in range(n)], coeffs, valid)


def _eq5_direct(scenes, kappa, i, j):
    """Eq. 5 by its definition, in float64, one pair at a time."""
    a = scenes.coefficients[i][scenes.valid[i]].astype(np.float64)
    b = scenes.coefficients[j][scenes.valid[j]].astype(np.float64)
    m, n = len(a), len(b)
    if m == 0 or n == 0:
        return abs(m - n) * kappa
    d = np.linalg.norm(a[:, None] - b[None], axis=-1)
    i_to_j, j_to_i = d.min(1).sum(), d.min(0).sum()
    smaller = i_to_j if m < n else j_to_i if m > n else 0.5 * (i_to_j + j_to_i)
    return smaller + abs(m - n) * kappa


def test_fast_table_equals_eq5_by_definition():
    scenes = _random_scenes(300, seed=3)
    kappa = auto_kappa(scenes)
    table = scene_distance_rows(scenes, slice(0, 300), kappa)
    direct = np.array([[_eq5_direct(scenes, kappa, i, j) for j in range(300)] for i in range(0, 300, 7)])
    # float32 with |a|^2 + |b|^2 - 2ab: ~1e-5 relative, and a few 1e-3 absolute where two lanes
    # coincide (sqrt of a rounding error); 1e-3 in coefficients is < 0.1 px of lane position.
    np.testing.assert_allclose(table[::7], direct, rtol=1e-5, atol=5e-3)
    np.testing.assert_allclose(np.diag(table), 0, atol=5e-3)


def _stored_blocks(tmp_path, monkeypatch, scenes, n_blocks):
    """Write ``scenes``' distance table as ``n_blocks`` blocks the way the workflow's jobs do."""
    import hdlane.structure.distance as structure

    monkeypatch.setattr(structure, "load_scene_lanes", lambda a, b: (scenes, []))
    paths = [tmp_path / f"b{b}.parquet" for b in range(n_blocks)]
    for b, path in enumerate(paths):
        write_distance_block("e", "f", "auto", n_blocks, b, path)
    return paths


def test_on_demand_rows_equal_the_stored_table(tmp_path, monkeypatch):
    from hdlane.structure.distance import SceneDistance

    scenes = _random_scenes(500, seed=4)
    paths = _stored_blocks(tmp_path, monkeypatch, scenes, 3)
    stored = BlockedMatrix(paths)
    on_demand = SceneDistance(scenes, stored.kappa)
    for i in (0, 1, 166, 167, 333, 499):
        assert np.array_equal(on_demand.row(i), stored.row(i))  # bit for bit, not approximately
    assert on_demand.farthest_pair() == stored.farthest_pair() == on_demand.farthest_pair(workers=2)
    np.testing.assert_allclose(on_demand.row_sums(workers=2), stored.row_sums(), rtol=1e-12)


def test_rows_do_not_depend_on_batch_or_chunk_size(monkeypatch):
    """Rows are computed in batches of scenes against chunks of columns; a stored block, a single
    greedy row and a streamed pass use different batches, so the values must not depend on them."""
    from hdlane.structure.distance import SceneDistance

    scenes = _random_scenes(700, seed=7)
    kappa = auto_kappa(scenes)
    reference = SceneDistance(scenes, kappa).rows(slice(0, 700))
    one_by_one = np.stack([SceneDistance(scenes, kappa).row32(i) for i in range(0, 700, 37)])
    assert np.array_equal(one_by_one, reference[::37])
    for lanes, values in ((1, 64), (4, 1000), (7, 5000), (64, 1 << 22)):
        monkeypatch.setattr(SceneDistance, "BATCH_LANE_ROWS", lanes)
        monkeypatch.setattr(SceneDistance, "CHUNK_VALUES", values)
        source = SceneDistance(scenes, kappa)
        assert np.array_equal(source.rows(slice(0, 700)), reference), (lanes, values)
        shuffled = np.random.default_rng(lanes).permutation(700)[:90]
        assert np.array_equal(source.rows_of(shuffled), reference[shuffled]), (lanes, values)


def test_on_demand_selection_equals_the_stored_table_selection_at_3000(tmp_path, monkeypatch):
    """The path for 100,000 frames (no table) picks exactly what the stored-table path picks."""
    from hdlane.structure.distance import SceneDistance

    scenes = _random_scenes(3000, seed=5)
    paths = _stored_blocks(tmp_path, monkeypatch, scenes, 2)
    stored = BlockedMatrix(paths)
    on_demand = SceneDistance(scenes, stored.kappa, workers=2)
    for method, k in (("greedy", 300), ("kcenter", 100), ("greedy_swap", 60)):
        assert select_diverse(on_demand, k, method=method) == select_diverse(stored, k, method=method), method


def test_select_scenes_on_demand_writes_the_same_manifest(tmp_path, monkeypatch):
    from hdlane.structure.scene_set import select_scenes

    scenes = _random_scenes(400, seed=6)
    paths = _stored_blocks(tmp_path, monkeypatch, scenes, 2)
    select_scenes(paths, 40, "greedy", 0, tmp_path / "t.parquet", tmp_path / "t.csv", {})
    select_scenes(None, 40, "greedy", 0, tmp_path / "o.parquet", tmp_path / "o.csv", {}, eigenlanes_path="e",
                  frames_path="f", kappa="auto", workers=2)
    assert (tmp_path / "t.csv").read_bytes() == (tmp_path / "o.csv").read_bytes()

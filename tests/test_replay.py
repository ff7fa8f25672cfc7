import numpy as np
import pytest

from pixel_b2pd.envs.base import TimeStep
from pixel_b2pd.errors import SnapshotError
from pixel_b2pd.replay import ReplayBuffer


def frame(episode: int, t: int) -> np.ndarray:
    """A 1x2x2 frame that encodes its episode and time step."""
    return np.full((1, 2, 2), 10 * episode + t, np.uint8)


def fill(buffer: ReplayBuffer, episodes: list[tuple[int, bool]], stack: int = 3) -> None:
    """Add episodes of the given lengths; each ends in termination (True) or truncation (False).

    Step t has reward t and, through the frame stack wrapper's layout, observation frame(e, t).
    """
    for e, (length, terminated) in enumerate(episodes):
        frames = [frame(e, 0)] * stack
        buffer.add(TimeStep(np.concatenate(frames), 0.0, 1.0, first=True, last=False))
        for t in range(1, length + 1):
            frames = (frames + [frame(e, t)])[-stack:]
            last = t == length
            buffer.add(TimeStep(np.concatenate(frames), float(t), 0.0 if (last and terminated) else 1.0,
                                first=False, last=last), action=np.full(2, t, np.float32))


def make(capacity=100, stack=3, nstep=3, gamma=0.9) -> ReplayBuffer:
    return ReplayBuffer(capacity, (1, 2, 2), np.uint8, stack, (2,), nstep, gamma, seed=0)


def newest_t(obs: np.ndarray) -> np.ndarray:
    return obs[:, -1, 0, 0]


def test_frame_stack_repeats_the_episodes_first_frame_and_never_crosses_episodes():
    buffer = make()
    fill(buffer, [(4, False), (3, True)])
    # Positions: episode 0 occupies 0..4, episode 1 occupies 5..8.
    stacked = buffer.stacked_frames(np.array([5, 6, 7, 2]))
    assert stacked[:, :, 0, 0].tolist() == [[10, 10, 10], [10, 10, 11], [10, 11, 12], [0, 1, 2]]


def test_nstep_rewards_and_discounts_by_hand():
    buffer = make()
    fill(buffer, [(4, False), (3, True)])
    batch = buffer.transitions(np.array([0, 2, 6, 7]))
    # from t=0 of episode 0: r1 + .9 r2 + .81 r3, discount .9^3, next obs t=3
    # from t=2 of episode 0: window cut at the (truncated) end: r3 + .9 r4, discount .9^2, next obs t=4
    # from t=1 of episode 1: r2 + .9 r3 where step 3 terminates: discount 0
    # from t=2 of episode 1: r3 only, terminal
    assert batch["reward"][:, 0] == pytest.approx([1 + 0.9 * 2 + 0.81 * 3, 3 + 0.9 * 4, 2 + 0.9 * 3, 3])
    assert batch["discount"][:, 0] == pytest.approx([0.729, 0.81, 0.0, 0.0])
    assert newest_t(batch["next_obs"]).tolist() == [3, 4, 13, 13]
    assert batch["action"][:, 0].tolist() == [1, 3, 2, 3]
    assert newest_t(batch["obs"]).tolist() == [0, 2, 11, 12]


def test_samples_never_start_at_an_episode_end_nor_straddle_episodes():
    buffer = make(capacity=1000)
    fill(buffer, [(5, False), (2, True), (7, False), (1, True), (6, False)])
    batch = buffer.sample(4000)
    obs_episode = batch["obs"][:, :, 0, 0] // 10
    next_episode = batch["next_obs"][:, :, 0, 0] // 10
    assert (obs_episode == obs_episode[:, -1:]).all() and (next_episode == obs_episode).all()
    assert (newest_t(batch["next_obs"]) > newest_t(batch["obs"])).all()


def test_one_step_transitions_are_every_stored_step_oldest_first_and_never_cross_episodes():
    buffer = make(capacity=8, nstep=3)
    fill(buffer, [(4, False), (3, True)])   # 9 entries in a ring of 8: episode 0's first has been overwritten
    transitions = buffer.one_step_transitions()
    # Starts: episode 0 at t = 3 only (t = 0 is overwritten, and the stacks of t = 1, 2 need it), episode 1 at
    # t = 0..2; never from an episode's last entry.
    assert newest_t(transitions["obs"]).tolist() == [3, 10, 11, 12]
    assert newest_t(transitions["next_obs"]).tolist() == [4, 11, 12, 13]
    assert transitions["reward"].tolist() == [4, 1, 2, 3]       # one step, whatever nstep is
    assert transitions["discount"].tolist() == [1, 1, 1, 0]     # the environment's: 0 at termination
    assert transitions["action"][:, 0].tolist() == [4, 1, 2, 3]


def test_the_newest_episodes_one_step_transitions_are_its_own_also_across_the_rings_end():
    buffer = make(capacity=8, nstep=3)
    assert newest_t(buffer.one_step_transitions(newest_episode=True)["obs"]).tolist() == []
    fill(buffer, [(2, False), (3, True)])   # positions 0..2 and 3..6
    transitions = buffer.one_step_transitions(newest_episode=True)
    assert newest_t(transitions["obs"]).tolist() == [10, 11, 12]
    assert newest_t(transitions["next_obs"]).tolist() == [11, 12, 13]
    assert transitions["reward"].tolist() == [1, 2, 3]
    fill(buffer, [(2, False), (3, False), (4, False)])   # the last episode's 5 entries wrap to positions 7, 0..3
    transitions = buffer.one_step_transitions(newest_episode=True)
    assert newest_t(transitions["obs"]).tolist() == [20, 21, 22, 23]
    assert transitions["action"][:, 0].tolist() == [1, 2, 3, 4]


def test_ring_wraparound_keeps_samples_consistent():
    buffer = make(capacity=23)
    fill(buffer, [(9, False)] * 7)
    assert len(buffer) == 23
    batch = buffer.sample(2000)
    obs = batch["obs"][:, :, 0, 0].astype(int)
    # each stack is consecutive frames of one episode (or repeats of its first)
    assert ((np.diff(obs, axis=1) == 0) | (np.diff(obs, axis=1) == 1)).all()
    assert (batch["next_obs"][:, -1, 0, 0] // 10 == obs[:, -1] // 10).all()


def test_bytes_per_step_at_84x84_rgb_with_stack_3():
    buffer = ReplayBuffer(1_000_000, (3, 84, 84), np.uint8, 3, (6,), 3, 0.99)
    assert buffer.bytes_per_step <= 22_000  # the reference stores 63.5 KB per step
    assert buffer.nbytes == 0, "memory grows with the contents, not the capacity"
    obs = np.zeros((9, 84, 84), np.uint8)
    buffer.add(TimeStep(obs, 0.0, 1.0, True, False))
    assert buffer.nbytes < 100 * 2**20 < buffer.max_nbytes


def segment_names(directory) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def assert_same_contents(buffer: ReplayBuffer, restored: ReplayBuffer) -> None:
    positions = np.arange(buffer.capacity)
    for name, field in buffer.fields.items():
        assert np.array_equal(field[positions], restored.fields[name][positions]), name
    assert restored.total_added == buffer.total_added


def test_persist_writes_only_new_entries_and_restore_reproduces_the_buffer(tmp_path):
    buffer = make(capacity=50)
    written = []
    for episodes in ([(9, False)] * 4, [(9, True)] * 5, [(9, False)] * 4):
        fill(buffer, episodes)
        state = buffer.persist(tmp_path)
        written.append(segment_names(tmp_path))
        ReplayBuffer.prune(tmp_path, state)   # what the trainer does once the snapshot file is written
        written.append(segment_names(tmp_path))
    # Each persist adds one segment covering only the new entries; pruning removes the fully overwritten ones.
    assert written[0] == written[1] == ["segment_000000000000_000000000040.npz"]
    assert written[2] == ["segment_000000000000_000000000040.npz", "segment_000000000040_000000000090.npz"]
    assert written[3] == ["segment_000000000040_000000000090.npz"]  # entries 0..39 are all overwritten
    assert written[5] == ["segment_000000000040_000000000090.npz", "segment_000000000090_000000000130.npz"]
    assert [name for name, _, _ in state["segments"]] == written[5]

    restored = make(capacity=50)
    restored.restore(tmp_path, state)
    buffer.end_episode()  # the interrupted episode ends at the snapshot
    assert_same_contents(buffer, restored)
    assert np.array_equal(buffer.sample(64)["obs"], restored.sample(64)["obs"])


def test_a_crash_before_the_snapshot_file_is_written_keeps_the_previous_snapshot_restorable(tmp_path):
    buffer = make(capacity=50)
    fill(buffer, [(9, False)] * 4)
    committed = buffer.persist(tmp_path)
    expected = make(capacity=50)
    expected.restore(tmp_path, committed)
    fill(buffer, [(9, True)] * 5)
    buffer.persist(tmp_path)   # overwrote every entry of the first segment; its snapshot was never written
    restored = make(capacity=50)
    restored.restore(tmp_path, committed)
    assert_same_contents(expected, restored)
    ReplayBuffer.prune(tmp_path, committed)   # resuming from the committed snapshot drops the unfinished write
    assert segment_names(tmp_path) == ["segment_000000000000_000000000040.npz"]


def test_an_entry_changed_after_it_was_persisted_is_written_again(tmp_path):
    buffer = make(capacity=100)
    fill(buffer, [(9, False)])
    obs = np.concatenate([frame(1, 0)] * 3)
    buffer.add(TimeStep(obs, 0.0, 1.0, first=True, last=False))
    for t in range(1, 4):
        buffer.add(TimeStep(obs, float(t), 1.0, first=False, last=False), action=np.ones(2, np.float32))
    state = buffer.persist(tmp_path)   # 14 entries, the newest in the middle of an episode
    # A resume from this state cuts the episode in progress: its newest entry becomes an episode's last.
    resumed = make(capacity=100)
    resumed.restore(tmp_path, state)
    assert resumed.fields["last"][13]
    fill(resumed, [(4, False)])
    state = resumed.persist(tmp_path)
    assert state["segments"][-1][1:] == [13, 19], "the segment starts at the changed entry"
    again = make(capacity=100)
    again.restore(tmp_path, state)
    assert again.fields["last"][13], "the cut is still there after the next resume"
    assert_same_contents(resumed, again)


def test_restore_refuses_missing_corrupt_and_mismatched_segments(tmp_path):
    buffer = make(capacity=100)
    fill(buffer, [(9, False)] * 2)
    state = buffer.persist(tmp_path)
    with pytest.raises(SnapshotError, match="replay_capacity=100"):
        make(capacity=60).restore(tmp_path, state)
    segment = tmp_path / "segment_000000000000_000000000020.npz"
    data = segment.read_bytes()
    segment.write_bytes(data[: len(data) // 2])
    with pytest.raises(SnapshotError, match="corrupt"):
        make(capacity=100).restore(tmp_path, state)
    segment.unlink()
    with pytest.raises(SnapshotError, match="missing"):
        make(capacity=100).restore(tmp_path, state)


def test_sampling_an_empty_buffer_explains_itself():
    buffer = make()
    fill(buffer, [(0, False)])
    with pytest.raises(RuntimeError, match="num_seed_frames"):
        buffer.sample(4)


def test_chunked_array_gathers_across_chunks_and_within_one():
    from pixel_b2pd.replay import ChunkedArray

    array = ChunkedArray(capacity=10, item_shape=(2,), dtype=np.float32, chunk_size=3)
    plain = np.arange(20, dtype=np.float32).reshape(10, 2)
    array.put(np.arange(10), plain)
    assert array.chunks[-1].shape == (1, 2), "the last chunk holds what is left of the capacity"
    across = np.array([[9, 0], [4, 5]])   # four chunks, in a 2-D index
    within = np.array([4, 3, 5, 4])       # one chunk
    np.testing.assert_array_equal(array[across], plain[across])
    np.testing.assert_array_equal(array[within], plain[within])
    assert array[7].tolist() == [14.0, 15.0]

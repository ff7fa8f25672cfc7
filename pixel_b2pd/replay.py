"""In-memory replay that stores each frame once and rebuilds frame stacks and n-step returns when sampling.

DrQ-v2's reference stores every stacked observation (3 frames) and loads it
through DataLoader workers. Here a ring of single frames is kept in chunks
allocated as they fill (memory grows with the contents, not the capacity), and
batches are gathered with vectorised numpy indexing in the training process.

Layout: position ``p`` holds the observation after a step together with the
action, reward and discount that led to it; an episode's first observation has
a zero action. A transition sampled at ``p`` is ``(obs_p, action_{p+1},
sum_i gamma^i r_{p+1+i}, gamma^m prod d, obs_{p+m})`` with ``m <= nstep``
steps, cut short at the episode's last observation so that no sample crosses
into another episode. A terminal step has discount 0, so nothing is bootstrapped
past it; a time-limit truncation keeps discount 1 and bootstraps.

Snapshots persist the ring incrementally: :meth:`persist` writes only the
entries added (or changed) since the previous call, as one segment file, and
returns the list of segments the contents are made of; :meth:`restore` reads
exactly those and :meth:`prune` deletes the others once a snapshot is safe.
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import SupportsInt, cast

import numpy as np

from pixel_b2pd.envs.base import TimeStep
from pixel_b2pd.errors import SnapshotError
from pixel_b2pd.files import atomic_write

CHUNK_BYTES = 64 * 2**20


class ChunkedArray:
    """A fixed-capacity array of items whose storage is allocated a chunk at a time, when first written."""

    def __init__(self, capacity: int, item_shape: tuple[int, ...], dtype: np.dtype, chunk_size: int):
        self.capacity, self.item_shape, self.dtype, self.chunk_size = capacity, tuple(item_shape), dtype, chunk_size
        self.chunks: list[np.ndarray | None] = [None] * (-(-capacity // chunk_size))

    def _chunk(self, index: int) -> np.ndarray:
        chunk = self.chunks[index]
        if chunk is None:
            rows = min(self.chunk_size, self.capacity - index * self.chunk_size)
            chunk = self.chunks[index] = np.zeros((rows, *self.item_shape), self.dtype)
        return chunk

    def __setitem__(self, position: int, value) -> None:
        self._chunk(position // self.chunk_size)[position % self.chunk_size] = value

    def __getitem__(self, positions):
        """Items at an int or an integer array of positions (any shape)."""
        if np.isscalar(positions):
            position = int(cast(SupportsInt, positions))   # an int or a NumPy integer
            return self._chunk(position // self.chunk_size)[position % self.chunk_size]
        positions = np.asarray(positions)
        flat = positions.ravel()
        chunk_ids, offsets = np.divmod(flat, self.chunk_size)
        if flat.size and chunk_ids.min() == chunk_ids.max():   # all in one chunk (always, in a small replay)
            return self._chunk(int(chunk_ids[0]))[offsets].reshape(*positions.shape, *self.item_shape)
        out = np.empty((flat.size, *self.item_shape), self.dtype)
        for chunk_id in np.unique(chunk_ids):
            mask = chunk_ids == chunk_id
            out[mask] = self._chunk(int(chunk_id))[offsets[mask]]
        return out.reshape(*positions.shape, *self.item_shape)

    def put(self, positions: np.ndarray, values: np.ndarray) -> None:
        """Vectorised assignment of ``values[i]`` to ``positions[i]``."""
        chunk_ids, offsets = np.divmod(np.asarray(positions), self.chunk_size)
        for chunk_id in np.unique(chunk_ids):
            mask = chunk_ids == chunk_id
            self._chunk(int(chunk_id))[offsets[mask]] = values[mask]

    @property
    def nbytes(self) -> int:
        return sum(c.nbytes for c in self.chunks if c is not None)

    @property
    def item_nbytes(self) -> int:
        return int(np.prod(self.item_shape, dtype=np.int64)) * np.dtype(self.dtype).itemsize


class ReplayBuffer:
    """Ring buffer of single frames; see the module docstring for the layout and sampling rules."""

    def __init__(self, capacity: int, frame_shape: tuple[int, ...], frame_dtype, frame_stack: int,
                 action_shape: tuple[int, ...], nstep: int, discount: float, seed: int = 0):
        if capacity < 2:
            raise ValueError(f"replay_capacity must be at least 2 steps, got {capacity}.")
        self.capacity = int(capacity)
        self.frame_shape = tuple(frame_shape)
        self.frame_stack = int(frame_stack)
        self.nstep = int(nstep)
        self.gamma = float(discount)
        self.rng = np.random.default_rng(seed)
        specs = {
            "frame": (self.frame_shape, np.dtype(frame_dtype)),
            "action": (tuple(action_shape), np.dtype(np.float32)),
            "reward": ((), np.dtype(np.float32)),
            "discount": ((), np.dtype(np.float32)),
            "episode_step": ((), np.dtype(np.int32)),
            "last": ((), np.dtype(np.bool_)),
        }
        step_bytes = sum(int(np.prod(shape, dtype=np.int64)) * dtype.itemsize for shape, dtype in specs.values())
        chunk_size = int(np.clip(CHUNK_BYTES // step_bytes, 256, 1 << 16))
        self.fields = {name: ChunkedArray(self.capacity, shape, dtype, chunk_size)
                       for name, (shape, dtype) in specs.items()}
        self.total_added = 0       # monotonic count of positions ever written
        self.persisted_upto = 0    # entries before this are on disk, unchanged since
        self.segments: list[tuple[str, int, int]] = []   # (file, begin, end) making up the persisted contents
        self._episode_step = -1

    # ------------------------------------------------------------------ size and memory
    def __len__(self) -> int:
        return min(self.total_added, self.capacity)

    @property
    def bytes_per_step(self) -> int:
        return sum(f.item_nbytes for f in self.fields.values())

    @property
    def max_nbytes(self) -> int:
        return self.bytes_per_step * self.capacity

    @property
    def nbytes(self) -> int:
        return sum(f.nbytes for f in self.fields.values())

    @property
    def newest(self) -> int:
        return (self.total_added - 1) % self.capacity

    # ------------------------------------------------------------------ writing
    def add(self, time_step: TimeStep, action: np.ndarray | None = None) -> None:
        """Store ``time_step``; ``action`` is the one that led to it (None for an episode's first step)."""
        if time_step.first or action is None:
            self._end_newest_episode()   # an episode abandoned mid-way ends here
            self._episode_step = 0
            action = np.zeros(self.fields["action"].item_shape, np.float32)
            reward, discount = 0.0, 1.0
        else:
            self._episode_step += 1
            reward, discount = time_step.reward, time_step.discount
        position = self.total_added % self.capacity
        observation = cast(np.ndarray, time_step.observation)   # the steps stored are observed ones
        frame = observation[-self.frame_shape[0]:] if self.frame_stack > 1 else observation
        values = {"frame": frame, "action": action, "reward": reward, "discount": discount,
                  "episode_step": self._episode_step, "last": time_step.last}
        for name, value in values.items():
            self.fields[name][position] = value
        self.total_added += 1

    def end_episode(self) -> None:
        """Mark the newest entry as its episode's last (an episode cut short by a restart)."""
        self._end_newest_episode()
        self._episode_step = -1

    def _end_newest_episode(self) -> None:
        if not self.total_added or self.fields["last"][self.newest]:
            return
        self.fields["last"][self.newest] = True
        # An entry already on disk changed: the next segment starts at it, so that a later restore sees the change.
        self.persisted_upto = min(self.persisted_upto, self.total_added - 1)

    # ------------------------------------------------------------------ sampling
    def _valid(self, positions: np.ndarray) -> np.ndarray:
        last = self.fields["last"][positions]
        valid = ~last & (positions != self.newest)
        if self.total_added > self.capacity:
            # Frames older than the ring's oldest entry have been overwritten.
            age = (positions - self.total_added) % self.capacity
            needed = np.minimum(self.fields["episode_step"][positions], self.frame_stack - 1)
            valid &= age >= needed
        return valid

    def _sample_positions(self, batch_size: int) -> np.ndarray:
        size = len(self)
        start = self.total_added - size
        positions = np.empty(batch_size, np.int64)
        todo = np.arange(batch_size)
        for _ in range(1000):
            candidates = (start + self.rng.integers(0, size, todo.size)) % self.capacity
            ok = self._valid(candidates)
            positions[todo[ok]] = candidates[ok]
            todo = todo[~ok]
            if todo.size == 0:
                return positions
        raise RuntimeError(
            f"The replay buffer holds no complete transition to sample ({size} entries); "
            "collect more steps before updating (num_seed_frames)."
        )

    def stacked_frames(self, positions: np.ndarray) -> np.ndarray:
        """Observations at ``positions``: the last ``frame_stack`` frames of each, repeating an episode's first."""
        if self.frame_stack == 1:
            return self.fields["frame"][positions]
        back = np.arange(self.frame_stack - 1, -1, -1)
        offsets = np.minimum(back[None, :], self.fields["episode_step"][positions][:, None])
        frames = self.fields["frame"][(positions[:, None] - offsets) % self.capacity]
        return frames.reshape(len(positions), self.frame_stack * self.frame_shape[0], *self.frame_shape[1:])

    def one_step_transitions(self, newest_episode: bool = False) -> dict[str, np.ndarray]:
        """Every stored one-step transition (obs, action, reward, discount, next_obs), oldest first.

        ``discount`` is the environment's (0 at a terminal step), without gamma. For
        an index over the replay's contents (NNAC's nearest neighbours); frame stacks
        are rebuilt as :meth:`sample` rebuilds them. ``newest_episode``: only those of
        the episode the newest entry belongs to (ICM's intrinsic return of an episode).
        """
        size = len(self)
        if newest_episode and size:
            size = min(size, int(self.fields["episode_step"][self.newest]) + 1)
        positions = (self.total_added - size + np.arange(size)) % self.capacity
        positions = positions[self._valid(positions)]
        following = (positions + 1) % self.capacity
        return {"obs": self.stacked_frames(positions), "action": self.fields["action"][following],
                "reward": self.fields["reward"][following], "discount": self.fields["discount"][following],
                "next_obs": self.stacked_frames(following)}

    def sample(self, batch_size: int) -> dict[str, np.ndarray]:
        """A batch of n-step transitions: obs, action, reward (B, 1), discount (B, 1), next_obs."""
        return self.transitions(self._sample_positions(batch_size))

    def transitions(self, positions: np.ndarray) -> dict[str, np.ndarray]:
        """The n-step transitions starting at ``positions`` (each a valid, non-last entry)."""
        batch_size = len(positions)
        reward = np.zeros(batch_size, np.float32)
        discount = np.ones(batch_size, np.float32)
        current = positions.copy()
        alive = np.ones(batch_size, bool)
        for _ in range(self.nstep):
            following = np.where(alive, (current + 1) % self.capacity, current)
            step_reward = self.fields["reward"][following]
            step_discount = self.fields["discount"][following]
            reward = np.where(alive, reward + discount * step_reward, reward)
            discount = np.where(alive, discount * self.gamma * step_discount, discount)
            current = following
            alive &= ~self.fields["last"][following] & (following != self.newest)
        return {
            "obs": self.stacked_frames(positions),
            "action": self.fields["action"][(positions + 1) % self.capacity],
            "reward": reward[:, None],
            "discount": discount[:, None],
            "next_obs": self.stacked_frames(current),
        }

    # ------------------------------------------------------------------ persistence
    def persist(self, directory: Path) -> dict:
        r"""Write the entries changed since the last call as one segment file; return what :meth:`restore` needs.

        The returned state lists every segment the current contents are made
        of. Nothing is deleted here: the caller :meth:`prune`\ s the directory
        once the snapshot that holds this state is safely written, so that a
        crash in between leaves the previous snapshot's segments intact.
        """
        directory.mkdir(parents=True, exist_ok=True)
        begin = max(self.persisted_upto, self.total_added - self.capacity)
        end = self.total_added
        if end > begin:
            positions = np.arange(begin, end) % self.capacity
            arrays = {name: field[positions] for name, field in self.fields.items()}
            path = directory / f"segment_{begin:012d}_{end:012d}.npz"
            atomic_write(path, lambda f: np.savez(f, **arrays))
            self.segments.append((path.name, begin, end))
        self.persisted_upto = end
        oldest_needed = self.total_added - self.capacity
        self.segments = [segment for segment in self.segments if segment[2] > oldest_needed]
        return {"total_added": self.total_added, "capacity": self.capacity,
                "rng": self.rng.bit_generator.state,
                "segments": [list(segment) for segment in self.segments]}

    @staticmethod
    def prune(directory: Path, state: dict) -> None:
        """Delete the segment files ``state`` does not use: overwritten entries and unfinished snapshots' writes."""
        keep = {name for name, _, _ in state["segments"]}
        for path in [*directory.glob("segment_*.npz"), *directory.glob("segment_*.npz.tmp")]:
            if path.name not in keep:
                with contextlib.suppress(OSError):
                    path.unlink()

    def restore(self, directory: Path, state: dict) -> None:
        """Reload the contents :meth:`persist` described in ``state``, exactly; files are left as they are."""
        if int(state["capacity"]) != self.capacity:
            raise SnapshotError(
                f"The snapshot's replay has capacity {state['capacity']} but this run asks for "
                f"{self.capacity}; resume with replay_capacity={state['capacity']}."
            )
        total = int(state["total_added"])
        oldest = max(total - self.capacity, 0)
        covered = oldest
        segments = [(str(name), int(begin), int(end)) for name, begin, end in state["segments"]]
        for name, begin, end in segments:
            if begin > covered:
                break   # a gap: reported below
            lo, hi = max(begin, oldest), min(end, total)
            if hi <= lo:
                continue
            path = directory / name
            try:
                with np.load(path, allow_pickle=False) as data:
                    arrays = {field: data[field][lo - begin: hi - begin] for field in self.fields}
            except FileNotFoundError:
                break
            except Exception as error:  # zip CRC mismatch, truncation, wrong arrays: the file is not what was written
                raise SnapshotError(
                    f"The replay segment {path} is corrupt ({type(error).__name__}: {error}); the snapshot "
                    "cannot be resumed exactly. It has been left as it is."
                ) from None
            short = [field for field, array in arrays.items() if len(array) != hi - lo]
            if short:
                raise SnapshotError(
                    f"The replay segment {path} holds fewer entries than its name says (steps {begin} to {end}; "
                    f"{', '.join(short)} end early): it is not the file the snapshot wrote, which cannot be "
                    "resumed exactly. It has been left as it is.")
            positions = np.arange(lo, hi) % self.capacity
            for field_name, field in self.fields.items():
                # Later segments overwrite earlier ones: an entry rewritten after a restore is in both.
                field.put(positions, arrays[field_name])
            covered = max(covered, hi)
        if covered < total:
            raise SnapshotError(
                f"The replay segments in {directory} hold entries up to {covered} but the snapshot "
                f"needs {total}: a segment file is missing, so this snapshot cannot be resumed exactly."
            )
        self.total_added = self.persisted_upto = total
        self.segments = segments
        self.rng.bit_generator.state = state["rng"]
        self.end_episode()

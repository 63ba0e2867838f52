"""Image logs in the layouts other than our own MCAP, read the same way: rosbag2 (a folder with
``metadata.yaml``, mcap or sqlite3 storage, or a bare ``.db3`` file), ROS 1 ``.bag`` files (both
through the ``rosbags`` library), EuRoC / TUM-VI folders (``mav0/camN/data.csv`` naming
``mav0/camN/data/<stamp_ns>.png``), plain folders of images (in name order, the numbers in
the names compared as numbers; stamps from ``--fps``) and video files (:mod:`.video`: MP4, MKV,
MOV, AVI, ..., stamped with the container's times, a segment of them with ``--start`` / ``--end``).

:func:`open_image_source` says which layout a path is (None: an MCAP file, read by
:mod:`.mcap_read`) and checks it: the camera (a bag's image topic, a dataset's ``camN``), the
files a ``data.csv`` names. :meth:`ImageSource.frames` decodes while iterating, as
:func:`~visnav_cli.io.mcap_read.iter_images` does: undecodable frames are skipped and counted in
a :class:`~visnav_cli.io.mcap_records.ReadStats`, damage stops the reading and is noted there,
McapError when not one frame could be decoded. A bag's camera (and an MCAP log's without a
``camera.yaml`` attachment) is its first CameraInfo on the image topic's sibling ``camera_info``
(else on the log's only CameraInfo topic). Stamps are the
messages' header stamps (the bag time when zero), the dataset's CSV, ``index / fps``, or a video
frame's presentation time, in int nanoseconds.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Literal

from visnav_cli.errors import CameraError, ConfigError, McapError
from visnav_cli.io.camera_files import camera_text
from visnav_cli.io.image_bytes import decode_gray
from visnav_cli.io.mcap_read import ImageFrame, _to_gray, camera_from_camera_info, iter_images
from visnav_cli.io.mcap_records import IMAGE_TYPES, MAGIC, NS_PER_S, ReadStats
from visnav_cli.io.mcap_summary import choose_image_topic, select_image_topic, summarize
from visnav_cli.io.ros_msgs import CAMERA_INFO, COMPRESSED_IMAGE
from visnav_cli.io.video import VIDEO_SUFFIXES, Video, is_video, open_video, segment_from_seconds, video_frames

Layout = Literal["rosbag2", "rosbag1", "db3", "euroc", "folder", "video"]
#: Files of a plain folder read as images.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".bmp", ".tif", ".tiff")
#: A bag's image message types (ROS 1 types are read under their ROS 2 names).
_BAG_IMAGE_TYPES = tuple(t for t in IMAGE_TYPES if t.startswith("sensor_msgs/"))


@dataclass(frozen=True)
class ImageSource:
    """An image log that is not an MCAP file, opened: ``topic`` is the bag topic, the dataset's
    camera (``cam0``) or the folder's (or video's) name; ``files`` (stamp_ns, file) of a folder
    layout; ``video`` a video file's segment;
    ``types`` a bag's topics -> message type; ``attachments`` holds ``camera.yaml`` when a bag's
    CameraInfo gives a camera (any model camera_from_camera_info reads), ``camera_note`` why it
    gives none when it has one."""

    path: Path
    layout: Layout
    topic: str
    n_images: int
    types: dict[str, str] = field(default_factory=dict)
    files: tuple[tuple[int, Path], ...] = ()
    attachments: dict[str, bytes] = field(default_factory=dict)
    camera_note: str = ""
    video: Video | None = None

    def frames(self, stats: ReadStats) -> Iterator[ImageFrame]:
        """The images in recording order (see the module's docstring)."""
        if self.video is not None:
            frames = video_frames(self.video, self.topic, stats)
        else:
            frames = self._files(stats) if self.files else self._bag_images(stats)
        yield from frames
        if stats.decoded == 0:
            problems = stats.problems()
            raise McapError(
                f"no readable image on {self.topic} in {self.path}" + (f" ({'; '.join(problems)})" if problems else "")
            )

    def messages(self, topics: Collection[str]) -> Iterator[tuple[str, Any]]:
        """``(topic, decoded message)`` of a bag's ``topics`` in bag order; reading stops silently at
        damage (the image pass reports it)."""
        stats = ReadStats()
        for topic, _, msg in _bag_messages(self.path, set(topics), stats):
            if msg is not None:
                yield topic, msg

    def _files(self, stats: ReadStats) -> Iterator[ImageFrame]:
        for stamp_ns, file in self.files:
            try:
                gray = decode_gray(file.read_bytes(), str(file))
            except OSError:
                gray = None
            if gray is None:
                stats.skipped += 1
                continue
            stats.decoded += 1
            yield ImageFrame(stamp_ns, stamp_ns, self.topic, gray)

    def _bag_images(self, stats: ReadStats) -> Iterator[ImageFrame]:
        for _, bag_time_ns, m in _bag_messages(self.path, {self.topic}, stats):
            gray = None
            if m is not None:
                try:
                    gray = _to_gray(m, self.types[self.topic] == COMPRESSED_IMAGE, self.topic)
                    stamp_ns = int(m.header.stamp.sec) * NS_PER_S + int(m.header.stamp.nanosec)
                except McapError:
                    raise
                except Exception:  # a damaged message: any field may hold anything
                    gray = None
            if gray is None:
                stats.skipped += 1
                continue
            stats.decoded += 1
            yield ImageFrame(stamp_ns or bag_time_ns, bag_time_ns, self.topic, gray)


# --- bags -------------------------------------------------------------------------------
@contextmanager
def _open_bag(path: Path) -> Iterator[tuple[list[Any], Callable[[list[Any]], Iterator[Any]], Callable[..., Any]]]:
    """``(connections, messages(connections), deserialize(raw, msgtype))`` of a bag, with rosbags:
    AnyReader for a rosbag2 folder and a ROS 1 bag, its sqlite3 storage reader for a bare .db3."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
    from rosbags.typesys import Stores, get_typestore

    humble = get_typestore(Stores.ROS2_HUMBLE)  # for bags without message definitions
    try:
        if path.suffix == ".db3" and path.is_file():
            storage = Sqlite3Reader(path)
            storage.open()
            reader: Any = storage
            messages, deserialize = storage.messages, humble.deserialize_cdr
        else:
            reader = AnyReader([path], default_typestore=humble)
            reader.open()
            messages, deserialize = reader.messages, reader.deserialize
        connections = list(reader.connections)
    except Exception as e:  # rosbags' readers raise classes of their own, and on damaged bytes anything
        raise McapError(f"{path} is not a readable bag: {_reason(e)}") from None
    try:
        yield connections, messages, deserialize
    finally:
        with suppress(Exception):  # closing a damaged bag
            reader.close()


def _reason(error: Exception) -> str:
    return str(error).splitlines()[0] if str(error) else type(error).__name__


def _bag_messages(path: Path, topics: set[str], stats: ReadStats) -> Iterator[tuple[str, int, Any]]:
    """``(topic, bag time ns, decoded message or None when undecodable)``; damage stops the
    reading and is noted in ``stats``."""
    with _open_bag(path) as (connections, messages, deserialize):
        wanted = [c for c in connections if c.topic in topics]
        if not wanted:
            return
        stream = messages(wanted)
        read = 0
        while True:
            try:
                connection, bag_time_ns, raw = next(stream)
            except StopIteration:
                return
            except Exception as e:  # damage inside the bag's records
                stats.damage = f"{path} is damaged after {read} message(s) ({_reason(e)})"
                return
            read += 1
            try:
                msg = deserialize(raw, connection.msgtype)
            except Exception:  # an undecodable message
                msg = None
            yield connection.topic, int(bag_time_ns), msg


def _lower_fields(msg: Any) -> Any:
    """A ROS 1 CameraInfo (``D``, ``K``) with the ROS 2 field names (``d``, ``k``)."""
    if not dataclasses.is_dataclass(msg):
        return msg
    return SimpleNamespace(**{f.name.lower(): getattr(msg, f.name) for f in dataclasses.fields(msg)})


def camera_info_topic(image_topic: str, types: dict[str, str]) -> str | None:
    """The CameraInfo topic of ``image_topic``: image_transport's sibling ``camera_info`` of the
    image's base topic (``/left/image_raw`` and ``/left/image_raw/compressed`` -> ``/left/camera_info``),
    else the log's only CameraInfo topic; None when there is neither (several, none of them the
    image's). ``types``: the log's topics -> message type."""
    camera_topics = sorted(t for t, msgtype in types.items() if msgtype == CAMERA_INFO)
    base = image_topic.removesuffix("/compressed")
    sibling = base.rsplit("/", 1)[0] + "/camera_info"
    if sibling in camera_topics:
        return sibling
    return camera_topics[0] if len(camera_topics) == 1 else None


def camera_attachment(
    messages: Callable[[list[str]], Iterator[tuple[str, Any]]], camera_topic: str | None
) -> tuple[dict[str, bytes], str]:
    """``({"camera.yaml": camera file text}, "")`` of the first CameraInfo on ``camera_topic`` (read
    with ``messages(topics)``, ``(topic, decoded message)`` in log order) when visnav reads its model
    (unified, plumb_bob, equidistant, ...), else ``({}, why not)`` ("" without one)."""
    for _, msg in messages([camera_topic]) if camera_topic else ():
        try:
            return {"camera.yaml": camera_text(camera_from_camera_info(_lower_fields(msg))).encode("utf-8")}, ""
        except CameraError as e:
            return {}, f"its CameraInfo on {camera_topic} is no camera visnav reads ({e})"
        except (AttributeError, TypeError, ValueError, IndexError):
            return {}, f"its CameraInfo on {camera_topic} is damaged"
    return {}, ""


def _open_bag_source(path: Path, layout: Layout, topic: str | None) -> ImageSource:
    with _open_bag(path) as (connections, _, _):
        types = {c.topic: c.msgtype for c in connections}
        counts: dict[str, int] = {}
        for c in connections:
            counts[c.topic] = counts.get(c.topic, 0) + int(c.msgcount)
    images = sorted(t for t, msgtype in types.items() if msgtype in _BAG_IMAGE_TYPES)
    chosen = choose_image_topic(path, topic, images, " with --topic")
    source = ImageSource(path, layout, chosen, counts[chosen], types)
    attachments, note = camera_attachment(source.messages, camera_info_topic(chosen, types))
    return dataclasses.replace(source, attachments=attachments, camera_note=note)


# --- folders ----------------------------------------------------------------------------
def _euroc_cameras(path: Path) -> dict[str, Path]:
    """Camera name (``cam0``) -> its folder, of a EuRoC / TUM-VI dataset at ``path`` (or its ``mav0``)."""
    base = path / "mav0" if (path / "mav0").is_dir() else path
    return {d.name: d for d in sorted(base.glob("cam*")) if (d / "data.csv").is_file()}


def _euroc_files(csv_path: Path) -> tuple[tuple[int, Path], ...]:
    """(stamp_ns, file) of every row of a EuRoC ``data.csv`` (``#timestamp [ns],filename``)."""
    try:
        lines = csv_path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise McapError(f"cannot read {csv_path}: {_reason(e)}") from None
    files = []
    for number, line in enumerate(lines, 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cells = [cell.strip() for cell in line.split(",")]
        if len(cells) != 2 or not cells[0].isdigit() or not cells[1]:
            raise McapError(f"{csv_path} line {number}: expected 'stamp_ns,filename', got {line[:80]!r}")
        file = csv_path.parent / "data" / cells[1]
        if not file.is_file():
            raise McapError(f"{csv_path} line {number} names {cells[1]}, which is not in {file.parent}")
        files.append((int(cells[0]), file))
    if not files:
        raise McapError(f"{csv_path} lists no image")
    return tuple(files)


def _name_order(path: Path) -> tuple[list[str | int], str]:
    """Sort key of a file name with its numbers compared as numbers: ``frame_2`` before ``frame_10``
    (then the name: ``frame_07`` before ``frame_7``)."""
    parts = re.split(r"(\d+)", path.name)  # text, number, text, ...
    return [int(part) if i % 2 else part for i, part in enumerate(parts)], path.name


def _folder_source(path: Path, topic: str | None, fps: float | None) -> ImageSource:
    cameras = _euroc_cameras(path)
    if cameras:
        name = choose_image_topic(path, topic, list(cameras), " with --topic")
        files = _euroc_files(cameras[name] / "data.csv")
        return ImageSource(path, "euroc", name, len(files), files=files)
    images = sorted((p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()), key=_name_order)
    if not images:
        raise McapError(
            f"{path} is a directory with no bag (metadata.yaml), no EuRoC / TUM-VI cameras "
            f"(mav0/cam*/data.csv) and no images ({', '.join(IMAGE_SUFFIXES)})"
        )
    if fps is None:
        raise ConfigError(f"{path} is a folder of {len(images)} images without stamps: give --fps, their frame rate")
    if topic is not None:
        raise ConfigError(f"{path} is a folder of images: it has no topics to choose from (--topic {topic})")
    files = tuple((round(i * NS_PER_S / fps), p) for i, p in enumerate(images))
    return ImageSource(path, "folder", path.name, len(files), files=files)


def is_plain_folder(path: Path) -> bool:
    """Whether ``path`` is a folder that is neither a rosbag2 bag nor a EuRoC / TUM-VI dataset."""
    return path.is_dir() and not (path / "metadata.yaml").is_file() and not _euroc_cameras(path)


#: What a teach or repeat log may be, for the error naming a file of another kind.
LOG_KINDS = (
    "an MCAP log (.mcap), a rosbag2 folder or .db3, a ROS 1 .bag, a video "
    f"({', '.join(sorted(VIDEO_SUFFIXES))}) or a folder of images"
)


def _video_source(path: Path, topic: str | None, start_s: float | None, end_s: float | None) -> ImageSource:
    if topic is not None:
        raise ConfigError(f"{path} is a video: it has no topics to choose from (--topic {topic})")
    video = open_video(path, segment_from_seconds(start_s, end_s))
    return ImageSource(path, "video", path.name, video.n_frames, video=video)


def _is_mcap(path: Path) -> bool:
    with suppress(OSError), open(path, "rb") as stream:
        return stream.read(len(MAGIC)) == MAGIC
    return False


def open_image_source(
    path: Path,
    topic: str | None = None,
    fps: float | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
) -> ImageSource | None:
    """The image log at ``path`` opened (None when it is to be read as an MCAP file: a .mcap file,
    a file starting with the MCAP magic, and a missing path); ``fps`` only for a plain folder of
    images, ``start_s`` / ``end_s`` (seconds in the file's time) only for a video. McapError for a
    file of another extension that is no MCAP file."""
    path = Path(path)
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise ConfigError(f"--fps must be a positive number of frames per second, got {fps!r}")
    if fps is not None and not is_plain_folder(path):
        raise ConfigError(f"--fps is for a plain folder of images; {path} has its own stamps")
    if (start_s is not None or end_s is not None) and not is_video(path):
        raise ConfigError(f"--start and --end cut a video; {path} is not one ({', '.join(sorted(VIDEO_SUFFIXES))})")
    if is_video(path) and path.is_file():
        return _video_source(path, topic, start_s, end_s)
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return _open_bag_source(path, "rosbag2", topic)
        return _folder_source(path, topic, fps)
    if path.is_file() and path.suffix in (".bag", ".db3"):
        return _open_bag_source(path, "rosbag1" if path.suffix == ".bag" else "db3", topic)
    if path.is_file() and path.suffix.lower() != ".mcap" and path.stat().st_size and not _is_mcap(path):
        raise McapError(f"{path} has an unknown extension ({path.suffix or 'none'}): give {LOG_KINDS}")
    return None


def iter_log_images(
    path: Path, topic: str | None, stats: ReadStats, fps: float | None = None
) -> tuple[int, Iterator[ImageFrame]]:
    """``(image count, images)`` of the image log at ``path`` in any layout."""
    source = open_image_source(path, topic, fps)
    if source is not None:
        return source.n_images, source.frames(stats)
    frames = iter_images(path, topic, stats)  # checks the file and the topic
    name = select_image_topic(path, topic)
    return sum(t.count for t in summarize(path).topics if t.topic == name), frames

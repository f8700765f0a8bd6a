"""A sweep job's config, composed once per set of config-group choices.

For every job of a sweep Hydra composes the job's config from scratch
(``ConfigLoaderImpl.load_sweep_config``): it parses the overrides, scans the
config search path, builds the defaults list, loads and merges every config
file of it, and only then applies the plain ``key=value`` overrides. With our
configs that costs about 0.09 s, as much as a logged episode of a small
scene, and it is paid twice per job: once in the launching process (the
sweeper's up-front check, see ``research/sweep/validation.py``) and once
where the job runs.

Two jobs that choose the same config groups (the same ``planner=...``,
``family=...``, ``hydra/launcher=...``, ...) differ only in the overrides
applied after the merge: ``seed=3`` against ``seed=4``. ``install()``
replaces ``load_sweep_config`` by the same composition with the merged
config kept per set of group overrides (in each process, for its lifetime)
and copied for each job; the plain overrides and Hydra's bookkeeping
(``hydra.overrides``, ``hydra.runtime``, ``hydra.job.override_dirname``)
are then applied to the copy as Hydra 1.3.8 applies them
(``ConfigLoaderImpl._load_configuration_impl``, mirrored line by line below).
A job's config is the one Hydra composes, key for key and flag for flag
(``tests/test_sweep_compose.py`` compares them on every kind of override); a
composition costs about 10 ms instead of 90 (half of it the copy).

Which override is a group choice is decided as Hydra decides it
(``defaults_list.Overrides``): a key that names a config group, with a
value that is not a dict. The defaults list depends on the group choices
only (Hydra allows interpolation in a defaults list of other group choices,
not of config values), so the merged config does too.
``RESEARCH_SWEEP_COMPOSE=hydra`` in the environment keeps Hydra's own
composition of every job.

The merges are kept per process. Our launcher's workers start before the
sweeper's up-front check, which merges in the launching process; the
launcher sends each job with the merge the check made (``shareable``,
pickled once), and a worker that has not merged those group choices yet
takes it (``adopt``) instead of merging again: 0.5 s of CPU less in the
bench's 40-job sweep on two workers (two group sets, each merged by each
worker).
"""

from __future__ import annotations

import copy
import os
import pickle
from dataclasses import dataclass
from typing import Any

from hydra._internal.config_loader_impl import ConfigLoaderImpl
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override
from hydra.errors import ConfigCompositionException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf, open_dict
from omegaconf.errors import OmegaConfBaseException

_HYDRA_LOAD_SWEEP_CONFIG = ConfigLoaderImpl.load_sweep_config
SEARCHPATH_KEY = "hydra.searchpath"


@dataclass
class _Merged:
    """What a composition leaves before the plain overrides: the merged
    config (struct mode, hydra node writable), the group choices, the config
    sources."""

    cfg: DictConfig
    known_choices: dict[str, Any]
    sources: list


_PARSER: OverridesParser | None = None
# (search path, config name, hydra.searchpath overrides) -> a repository
# only asked which config groups exist; (..., group overrides) -> _Merged
_GROUP_REPOS: dict[tuple, Any] = {}
_MERGED: dict[tuple, tuple[tuple, _Merged]] = {}


def _parser() -> OverridesParser:
    global _PARSER
    if _PARSER is None:
        _PARSER = OverridesParser.create()
    return _PARSER


def _file_stamp(loader: ConfigLoaderImpl) -> tuple:
    """Every file of the loader's file-system config sources with its size
    and modification time: a merged config is reused only while the files
    it came from are unchanged."""
    stamp = []
    for element in loader.get_search_path().get_path():
        path = element.path or ""
        if "://" in path and not path.startswith("file://"):
            continue  # pkg:// (installed packages) and structured:// do not change in a process
        root = path.removeprefix("file://")
        for dirpath, _, files in sorted(os.walk(root)):
            for name in sorted(files):
                st = os.stat(os.path.join(dirpath, name))
                stamp.append((dirpath, name, st.st_size, st.st_mtime_ns))
    return tuple(stamp)


def _is_group_override(override: Override, repo) -> bool:
    """Hydra's own split (hydra._internal.defaults_list.Overrides)."""
    return not isinstance(override.value(), dict) and repo.group_exists(override.key_or_group)


def _split(loader: ConfigLoaderImpl, config_name: str | None, overrides: list[str]):
    """The parsed overrides, the key of their merge (search path, config
    name, hydra.searchpath overrides, group overrides), the searchpath
    overrides, the group overrides and the plain ones; None for sweep
    syntax (left to Hydra)."""
    parsed = _parser().parse_overrides(overrides=overrides)
    if any(o.is_sweep_override() for o in parsed):
        return None
    searchpath = tuple(o.input_line for o in parsed if o.get_key_element() == SEARCHPATH_KEY)
    search = tuple((e.provider, e.path) for e in loader.get_search_path().get_path())
    repo_key = (search, config_name, searchpath)
    if repo_key not in _GROUP_REPOS:
        # asked only which groups exist; every merge gets a repository of its own
        _GROUP_REPOS[repo_key] = loader._parse_overrides_and_create_caching_repo(config_name, list(searchpath))[1]
    group_repo = _GROUP_REPOS[repo_key]
    is_group = [_is_group_override(o, group_repo) for o in parsed]
    groups = [o for o, g in zip(parsed, is_group) if g]
    plain = [o for o, g in zip(parsed, is_group) if not g]
    return parsed, (*repo_key, tuple(o.input_line for o in groups)), searchpath, groups, plain


def compose(loader: ConfigLoaderImpl, config_name: str | None, overrides: list[str]) -> DictConfig:
    """``loader.load_configuration(config_name, overrides, RunMode.RUN)``,
    with the merge before the plain overrides done once per set of group
    overrides. Overrides it does not handle (sweep syntax) go to Hydra."""
    from hydra import __version__, version
    from hydra._internal.config_loader_impl import get_overrides_dirname
    from hydra.conf import ConfigSourceInfo
    from hydra.core.utils import JobRuntime

    split = _split(loader, config_name, overrides)
    if split is None:
        return loader.load_configuration(config_name=config_name, overrides=overrides, run_mode=RunMode.RUN)
    parsed, key, searchpath, groups, plain = split

    loader.ensure_main_config_source_available()
    loader.validate_sweep_overrides_legal(overrides=parsed, run_mode=RunMode.RUN, from_shell=True)
    stamp = _file_stamp(loader)
    kept = _MERGED.get(key)
    if kept is not None and kept[0] == stamp:
        merged = kept[1]
    else:
        merged = _merge(loader, config_name, [o.input_line for o in groups], searchpath)
        _MERGED[key] = (stamp, merged)
    cfg = copy.deepcopy(merged.cfg)

    # from here on as ConfigLoaderImpl._load_configuration_impl (Hydra 1.3.8)
    try:
        ConfigLoaderImpl._apply_overrides_to_config(plain, cfg)
        app_overrides = []
        for override in parsed:
            if override.is_hydra_override():
                cfg.hydra.overrides.hydra.append(override.input_line)
            else:
                cfg.hydra.overrides.task.append(override.input_line)
                app_overrides.append(override)

        with open_dict(cfg.hydra):
            cfg.hydra.runtime.choices.update(merged.known_choices)
            for key in cfg.hydra.job.env_copy:
                cfg.hydra.job.env_set[key] = os.environ[key]

        cfg.hydra.runtime.version = __version__
        cfg.hydra.runtime.version_base = version.getbase()
        cfg.hydra.runtime.cwd = os.getcwd()
        cfg.hydra.runtime.config_sources = [
            ConfigSourceInfo(path=x.path, schema=x.scheme(), provider=x.provider) for x in merged.sources
        ]
        if "name" not in cfg.hydra.job:
            cfg.hydra.job.name = JobRuntime().get("name")
        cfg.hydra.job.override_dirname = get_overrides_dirname(
            overrides=app_overrides,
            kv_sep=cfg.hydra.job.config.override_dirname.kv_sep,
            item_sep=cfg.hydra.job.config.override_dirname.item_sep,
            exclude_keys=cfg.hydra.job.config.override_dirname.exclude_keys,
        )
        cfg.hydra.job.config_name = config_name
    except OmegaConfBaseException as e:  # as load_configuration wraps it
        raise ConfigCompositionException().with_traceback(e.__traceback__) from e
    return cfg


def _merge(loader: ConfigLoaderImpl, config_name: str | None, group_lines: list[str],
           searchpath: tuple[str, ...]) -> _Merged:
    """The first half of ``_load_configuration_impl``: the defaults list of
    the group overrides and the merge of its configs, in struct mode."""
    from hydra._internal.defaults_list import create_defaults_list

    try:
        parsed, repo = loader._parse_overrides_and_create_caching_repo(config_name, [*searchpath, *group_lines])
        defaults_list = create_defaults_list(
            repo=repo, config_name=config_name, overrides_list=parsed, prepend_hydra=True, skip_missing=False,
        )
        stray = [o.input_line for o in defaults_list.config_overrides if o.input_line not in searchpath]
        if stray:  # the split in compose and Hydra's disagree: never expected
            raise AssertionError(f"taken for config-group overrides but not: {stray}")
        cfg = loader._compose_config_from_defaults_list(defaults=defaults_list.defaults, repo=repo)
        OmegaConf.set_struct(cfg, True)
        OmegaConf.set_readonly(cfg.hydra, False)
    except OmegaConfBaseException as e:
        raise ConfigCompositionException().with_traceback(e.__traceback__) from e
    return _Merged(cfg=cfg, known_choices=dict(defaults_list.overrides.known_choices), sources=repo.get_sources())


def load_sweep_config(self: ConfigLoaderImpl, master_config: DictConfig, sweep_overrides: list[str]) -> DictConfig:
    """``ConfigLoaderImpl.load_sweep_config`` with ``compose`` (Hydra 1.3.8's
    body otherwise)."""
    sweep_config = compose(self, master_config.hydra.job.config_name, _sweep_overrides(master_config, sweep_overrides))
    OmegaConf.copy_cache(from_config=master_config, to_config=sweep_config)
    return sweep_config


def _sweep_overrides(master_config: DictConfig, sweep_overrides: list[str]) -> list[str]:
    overrides = OmegaConf.to_container(master_config.hydra.overrides.hydra)
    assert isinstance(overrides, list)
    return overrides + list(sweep_overrides)


# key -> (the stamp it was kept with, that merge pickled): pickled once
_PICKLED: dict[tuple, tuple[tuple, bytes]] = {}


def shareable(loader: ConfigLoaderImpl, master_config: DictConfig, sweep_overrides: list[str]) -> tuple | None:
    """The merge a sweep job's composition starts from, for a process that
    will compose the job (a launcher's worker): ``(key, stamp, pickled
    merge)`` when this process keeps it (the sweeper's up-front check merged
    it here), else None. A worker started before the check then skips the
    merge (0.1 s; pickled 55 KB, 2 ms to load) with ``adopt``."""
    split = _split(loader, master_config.hydra.job.config_name, _sweep_overrides(master_config, sweep_overrides))
    if split is None or (kept := _MERGED.get(split[1])) is None:
        return None
    key, (stamp, merged) = split[1], kept
    if key not in _PICKLED or _PICKLED[key][0] != stamp:
        _PICKLED[key] = (stamp, pickle.dumps(merged))
    return key, stamp, _PICKLED[key][1]


def adopt(shared: tuple) -> None:
    """Keep a merge another process made (``shareable``), unless this one
    keeps that merge already. It is used only while the config files have
    the stamp it was made with (``compose`` checks it as for its own)."""
    key, stamp, payload = shared
    if key not in _MERGED:
        _MERGED[key] = (stamp, pickle.loads(payload))


def installed() -> bool:
    return ConfigLoaderImpl.load_sweep_config is load_sweep_config


def install() -> None:
    """Make Hydra compose sweep jobs with ``compose`` (idempotent).
    ``RESEARCH_SWEEP_COMPOSE=hydra`` keeps Hydra's composition."""
    if os.environ.get("RESEARCH_SWEEP_COMPOSE") == "hydra":
        ConfigLoaderImpl.load_sweep_config = _HYDRA_LOAD_SWEEP_CONFIG  # type: ignore[method-assign]
        return
    ConfigLoaderImpl.load_sweep_config = load_sweep_config  # type: ignore[method-assign]



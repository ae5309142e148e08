"""``detect --vocabulary VOCAB.json`` reaches RunOptions.vocabulary (absolute), for one take and a batch alike."""

import argparse
import os

from dance_keypose.cli import detect
from dance_keypose.cli import jobs as jobs_module


def test_the_vocabulary_file_reaches_the_run_options():
    parser = detect.add_parser(argparse.ArgumentParser().add_subparsers())
    assert jobs_module.options_from_args(parser.parse_args(["t.blend"])).vocabulary is None
    opts = jobs_module.options_from_args(parser.parse_args(["a.blend", "b.blend", "--vocabulary", "v.json"]))
    assert opts.vocabulary == os.path.abspath("v.json")

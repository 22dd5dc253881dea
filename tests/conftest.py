import os
import sys

sys.path.insert(0, os.path.dirname(__file__))

#: The modules that hold the longest tests (5-20 s of CPU each; the median test takes under
#: 0.1 s) run first, each with its longest first: pytest-xdist hands tests out in this order,
#: so no worker is left running one of them while the other has nothing more to do. A module
#: stays in one piece (its module-scoped fixtures are made once a worker).
FIRST_MODULES = ("test_hostile.py", "test_fastpaths.py", "test_start_methods.py",
                 "test_sweep.py", "test_docs.py", "test_csvblocks.py", "test_fig11.py",
                 "test_stopgo.py", "test_per.py", "test_lines.py")
FIRST = ("test_tiny_files_that_declare_gigabytes", "test_every_reader_survives_damaged_files",
         "test_damaged_reader_inputs_are_one_line", "test_a_local_dask_cluster",
         "test_ctrl_c_says_what_was_kept", "test_dask_local_cluster",
         "test_examples_print_what_the_docs_show[README.md-Bounds",
         "test_blocks_give_the_values_of_one_loadtxt", "test_svg_and_pdf_hold_no_raster_image")


def pytest_collection_modifyitems(items):
    def rank(item):
        module = item.path.name
        first = [i for i, name in enumerate(FIRST) if item.name.startswith(name)]
        return (FIRST_MODULES.index(module) if module in FIRST_MODULES else len(FIRST_MODULES),
                first[0] if first else len(FIRST))

    items.sort(key=rank)  # stable: the order of collection within a rank

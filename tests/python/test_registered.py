"""Every unittest of tests/python is a ctest of its own (CMakeLists.txt names each one), so a test
written and not named there would never run in CI: this one fails on such a test, naming it."""
import importlib
import os
import re
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))


class Registered(unittest.TestCase):
    def test_every_python_test_is_registered_with_ctest(self):
        with open(os.path.join(HERE, "CMakeLists.txt")) as f:
            cmake = f.read()
        registered = set(re.findall(r"\b([A-Z]\w*\.test_\w+)", cmake))
        sys.path.insert(0, HERE)
        found = []
        for file in sorted(os.listdir(HERE)):
            if not (file.startswith("test_") and file.endswith(".py")):
                continue
            module = importlib.import_module(file[:-3])
            for name, case in vars(module).items():
                if isinstance(case, type) and issubclass(case, unittest.TestCase) and case.__module__ == module.__name__:
                    found += [(file, f"{name}.{test}") for test in unittest.TestLoader().getTestCaseNames(case)]
        self.assertGreater(len(found), 10, "no tests found: wrong folder?")
        missing = [f"{file}: {test}" for file, test in found if test not in registered]
        self.assertEqual(missing, [], "tests not named in tests/python/CMakeLists.txt, so never run by ctest")


if __name__ == "__main__":
    unittest.main()

"""Print the include folders of the cmeel wheels the core is built against (for CMake).

Each is found from its installed distribution (``importlib.metadata``), so it works in pip's
isolated build environment and in a plain virtual environment alike.
"""

from importlib.metadata import PackageNotFoundError, distribution

WHEELS = {
    "cmeel-eigen": "cmeel.prefix/include/eigen3",
    "libpinocchio": "cmeel.prefix/include",
    "cmeel-boost": "cmeel.prefix/include",
    "proxsuite": "cmeel.prefix/include",
}

folders = []
for name, relative in WHEELS.items():
    try:
        folder = str(distribution(name).locate_file(relative))
    except PackageNotFoundError as err:
        raise SystemExit(f"wbc core build: the build requirement {name} is not installed") from err
    if folder not in folders:
        folders.append(folder)
print(";".join(folders))

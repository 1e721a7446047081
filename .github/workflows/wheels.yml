# Wheels for every supported platform and Blender Python (cp311: Blender 4.2
# LTS to 5.0; cp313: 5.1+) with cibuildwheel (configuration in
# pyproject.toml [tool.cibuildwheel]), then one extension zip per platform
# holding both wheels (scripts/build_extension.py), checked with Blender's own
# extension validator. docs/packaging.md says which of these builds have
# actually been run; the Linux x86-64 cp311 wheel is also built and tested by
# scripts/test on every CI run (.ci/run).
name: wheels

on:
  push:
    tags: ["v*"]
  workflow_dispatch:

jobs:
  wheels:
    name: wheels ${{ matrix.platform }}
    runs-on: ${{ matrix.runner }}
    strategy:
      fail-fast: false
      matrix:
        include:
          - { platform: linux-x64, runner: ubuntu-24.04, cibw_platform: linux, archs: x86_64 }
          - { platform: linux-arm64, runner: ubuntu-24.04-arm, cibw_platform: linux, archs: aarch64 }
          - { platform: macos-arm64, runner: macos-14, cibw_platform: macos, archs: arm64 }
          - { platform: windows-x64, runner: windows-2022, cibw_platform: windows, archs: AMD64 }
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - run: python -m pip install cibuildwheel==3.*
      - run: python -m cibuildwheel --platform ${{ matrix.cibw_platform }} --archs ${{ matrix.archs }} --output-dir wheelhouse
      - uses: actions/upload-artifact@v4
        with:
          name: wheels-${{ matrix.platform }}
          path: wheelhouse/*.whl

  extension:
    name: extension ${{ matrix.platform }}
    needs: wheels
    runs-on: ubuntu-24.04
    strategy:
      fail-fast: false
      matrix:
        platform: [linux-x64, linux-arm64, macos-arm64, windows-x64]
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - uses: actions/download-artifact@v4
        with:
          name: wheels-${{ matrix.platform }}
          path: wheelhouse
      # One zip per platform with every Python's wheel (Blender installs the
      # one matching its Python); tests/packaging/test_extension_platforms.py runs this
      # step on fake wheels of each platform.
      - name: pack
        shell: bash
        run: |
          args=()
          for w in wheelhouse/motionpatch-*.whl; do args+=(--wheel "$w"); done
          python scripts/build_extension.py --out dist "${args[@]}"
      - name: Blender's extension validator
        shell: bash
        run: |
          python -m pip install 'bpy==4.5.*'
          python scripts/validate_extension.py dist/motion_patches-*-${{ matrix.platform }}.zip
      - uses: actions/upload-artifact@v4
        with:
          name: extension-${{ matrix.platform }}
          path: dist/motion_patches-*-${{ matrix.platform }}.zip

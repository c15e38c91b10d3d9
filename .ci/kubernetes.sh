#!/usr/bin/env bash
# CI: the Kubernetes manifests of deploy/kubernetes, which no cluster here
# can run: validated against the Kubernetes API's schemas (strict: unknown
# fields are errors) by kubernetes-validate from PyPI, which ships them, for
# the oldest version the manifests need (backoffLimitPerIndex: 1.29) and the
# newest it knows; then checked for what a schema cannot see: an Indexed
# Job whose shard count in the command is its completions, on the volume
# the claim provides.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/kubernetes-validate
if [ ! -x "$venv/bin/kubernetes-validate" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q --disable-pip-version-check kubernetes-validate
fi
for version in 1.29.0 1.37.0; do
    "$venv/bin/kubernetes-validate" --strict --quiet -k "$version" deploy/kubernetes/*.yaml
done
"$venv/bin/python" - <<'PY'
import re
import yaml

docs = {}
for name in ["parts-pvc", "shards-job", "merge-job", "fetch-pod"]:
    with open(f"deploy/kubernetes/{name}.yaml") as f:
        docs[name] = yaml.safe_load(f)
job = docs["shards-job"]["spec"]
assert job["completionMode"] == "Indexed", "the shards' Job must be Indexed"
container = job["template"]["spec"]["containers"][0]
command = " ".join(container["command"] + container["args"])
shard = re.search(r'--shard "\$JOB_COMPLETION_INDEX/(\d+)"', command)
assert shard, f"no --shard $JOB_COMPLETION_INDEX/N in {command!r}"
n = int(shard.group(1))
assert job["completions"] == n, f"completions {job['completions']}, but the command splits in {n}"
threads = int(re.search(r"--threads (\d+)", command).group(1))
assert threads >= n, f"--threads {threads} gives fewer lanes than {n} shards"
claim = docs["parts-pvc"]["metadata"]["name"]
assert "ReadWriteMany" in docs["parts-pvc"]["spec"]["accessModes"]
for name in ["shards-job", "merge-job", "fetch-pod"]:
    spec = docs[name]["spec"]
    spec = spec["template"]["spec"] if "template" in spec else spec
    claims = [v["persistentVolumeClaim"]["claimName"] for v in spec["volumes"]]
    assert claims == [claim], f"{name} mounts {claims}, not {claim}"
    mounts = [m["mountPath"] for m in spec["containers"][0]["volumeMounts"]]
    assert mounts == ["/parts"], f"{name} mounts the parts at {mounts}"
print(f"deploy/kubernetes: valid; an Indexed Job of {n} shards ({threads} threads in all) on claim {claim}")
PY

"""Validates the custom resources of rendered manifests against the openAPIV3Schema of vendored CRDs.

    python validate_crds.py --crd CRD.yaml [--crd ...] MANIFEST.yaml [...]

Every object whose apiVersion group is one of the CRDs' groups must match a served version of a CRD of its
kind, and its spec must validate against that version's schema, unknown fields refused (as `kubectl apply`'s
strict field validation refuses them). Objects of other groups are left to kubernetes-validate. The CEL rules
(x-kubernetes-validations) are not evaluated. Exit status 1 with one line per problem.
"""

import argparse
import sys

import jsonschema
import yaml


def strict(schema):
    """The schema with `additionalProperties: false` wherever an object lists its properties (as the API
    server's structural schemas prune, and strict validation refuses, unknown fields)."""
    if isinstance(schema, dict):
        out = {k: strict(v) for k, v in schema.items() if not k.startswith("x-kubernetes-")}
        if (
            "properties" in schema
            and "additionalProperties" not in schema
            and not schema.get("x-kubernetes-preserve-unknown-fields")
        ):
            out["additionalProperties"] = False
        # OpenAPI's `nullable` is not JSON Schema: allow null where it is set.
        if out.pop("nullable", False) and "type" in out:
            out["type"] = [out["type"], "null"]
        return out
    if isinstance(schema, list):
        return [strict(v) for v in schema]
    return schema


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--crd", action="append", required=True)
    ap.add_argument("manifests", nargs="+")
    args = ap.parse_args()
    kinds = {}
    groups = set()
    for path in args.crd:
        with open(path) as f:
            crd = yaml.safe_load(f)
        spec = crd["spec"]
        groups.add(spec["group"])
        for v in spec["versions"]:
            if v.get("served"):
                schema = strict(v["schema"]["openAPIV3Schema"])
                # metadata is checked by the API server's own rules, not the CRD's schema.
                schema["properties"]["metadata"] = {"type": "object"}
                kinds[(spec["group"], v["name"], spec["names"]["kind"])] = schema
    problems = []
    checked = 0
    for path in args.manifests:
        with open(path) as f:
            docs = [d for d in yaml.safe_load_all(f) if d]
        for d in docs:
            group, _, version = str(d.get("apiVersion", "")).rpartition("/")
            if group not in groups:
                continue
            name = f"{path}: {d.get('kind')}/{(d.get('metadata') or {}).get('name')}"
            schema = kinds.get((group, version, d.get("kind")))
            if schema is None:
                problems.append(f"{name}: no served CRD version for {d.get('apiVersion')} {d.get('kind')}")
                continue
            v = jsonschema.Draft7Validator(schema)
            errors = sorted(v.iter_errors(d), key=lambda e: list(e.path))
            for e in errors:
                where = ".".join(str(p) for p in e.path) or "(root)"
                problems.append(f"{name}: {where}: {e.message}")
            checked += 1
            if not errors:
                print(f"ok {name} against {group}/{version} {d['kind']}")
    for p in problems:
        print(f"error: {p}", file=sys.stderr)
    if checked == 0 and not problems:
        print("note: no custom resources in these manifests")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()

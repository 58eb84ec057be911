package main

import (
	"fmt"
	"os"
	"path/filepath"
	"regexp"
	"strings"

	kustomize "sigs.k8s.io/kustomize/api/types"
	"sigs.k8s.io/yaml"
)

var jsonUnknownField = regexp.MustCompile(`unknown field "([^"]+)"`)

// checkKustomization decodes a Kustomization into kustomize's own type with
// kustomize's own Unmarshal (unknown fields are errors), adds the duplicate
// keys kustomize's decoder lets through, kustomize's apiVersion/kind and
// emptiness rules, its deprecation warnings (as errors: a checked-in file
// should not need `kustomize edit fix`), and that every listed resource
// exists beside it (what `kubectl apply -k` reads).
func checkKustomization(dir string, doc document) []Problem {
	at := func(field, message string) Problem {
		return Problem{Document: doc.index, Line: doc.firstLine, Kind: kustomize.KustomizationKind,
			Field: field, Message: message}
	}
	var problems []Problem
	if _, err := yaml.YAMLToJSONStrict(doc.text); err != nil {
		p := strictProblem(doc, err)
		p.Kind = kustomize.KustomizationKind
		problems = append(problems, p)
	}
	var k kustomize.Kustomization
	if err := k.Unmarshal(doc.text); err != nil {
		field := ""
		if m := jsonUnknownField.FindStringSubmatch(err.Error()); m != nil {
			field = m[1]
		}
		message := strings.TrimPrefix(err.Error(), "invalid Kustomization: ")
		if field != "" {
			message = "unknown field (not in kustomize's Kustomization type)"
		}
		return append(problems, at(field, message))
	}
	for _, e := range k.EnforceFields() {
		problems = append(problems, at("apiVersion", e))
	}
	if err := k.CheckEmpty(); err != nil {
		problems = append(problems, at("", err.Error()))
	}
	for _, warning := range *k.CheckDeprecatedFields() {
		problems = append(problems, at("", strings.TrimPrefix(warning, "# Warning: ")))
	}
	for i, resource := range k.Resources {
		if strings.Contains(resource, "://") {
			continue // a remote base: not ours to check offline
		}
		if _, err := os.Stat(filepath.Join(dir, resource)); err != nil {
			problems = append(problems, at(fmt.Sprintf("resources[%d]", i),
				fmt.Sprintf("%s: no such file or directory beside the kustomization", resource)))
		}
	}
	return problems
}

package main

import (
	"os"
	"path/filepath"
	"sort"

	kustomize "sigs.k8s.io/kustomize/api/types"
)

// validateDir checks every *.yaml file directly in dir and returns the
// problems (none: valid) and the number of documents checked.
func validateDir(dir string) ([]Problem, int, error) {
	files, err := filepath.Glob(filepath.Join(dir, "*.yaml"))
	if err != nil {
		return nil, 0, err
	}
	sort.Strings(files)
	d := newDecoder(newScheme())
	var problems []Problem
	checked := 0
	for _, path := range files {
		content, err := os.ReadFile(path)
		if err != nil {
			return nil, 0, err
		}
		name := filepath.Base(path)
		for _, doc := range splitDocuments(content) {
			found, counted := validateDocument(d, dir, doc)
			if counted {
				checked++
			}
			for _, p := range found {
				p.File = name
				problems = append(problems, p)
			}
		}
	}
	if len(files) == 0 {
		problems = append(problems, Problem{File: dir, Message: "no *.yaml manifests here"})
	}
	return problems, checked, nil
}

// validateDocument decodes one document strictly and validates it; counted
// is false for a document of comments only.
func validateDocument(d decoder, dir string, doc document) (problems []Problem, counted bool) {
	obj, meta, problems := d.decode(doc)
	if obj == nil && problems == nil {
		return nil, false
	}
	if meta.Kind == kustomize.KustomizationKind || meta.Kind == kustomize.ComponentKind {
		return checkKustomization(dir, doc), true
	}
	if obj == nil {
		return problems, true
	}
	for _, e := range validateObject(obj) {
		problems = append(problems, Problem{Document: doc.index, Line: doc.firstLine, Kind: meta.Kind,
			Name: meta.Metadata.Name, Field: e.Field, Message: e.ErrorBody()})
	}
	return problems, true
}

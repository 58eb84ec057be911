// Command validate checks Kubernetes manifests offline against Kubernetes'
// own types: every document of every *.yaml file in the given directories
// (default: deploy/k8s, the parent of this module) is decoded strictly into
// the k8s.io/api type its apiVersion and kind name, then validated with what
// the API's published modules offer without a cluster (see
// validate_object.go); Kustomization documents against kustomize's own type.
//
// Exit 0 if every document is valid, 1 with one line per problem (file,
// document, field, message) otherwise, 2 on a usage or I/O error.
//
// Usage (from deploy/k8s/validate): go run . [DIR...]
package main

import (
	"fmt"
	"os"
)

func main() {
	dirs := os.Args[1:]
	if len(dirs) == 0 {
		dirs = []string{".."}
	}
	failed := false
	for _, dir := range dirs {
		problems, checked, err := validateDir(dir)
		if err != nil {
			fmt.Fprintf(os.Stderr, "validate: %s: %v\n", dir, err)
			os.Exit(2)
		}
		for _, p := range problems {
			fmt.Printf("validate: %s\n", p)
		}
		if len(problems) > 0 {
			failed = true
			continue
		}
		fmt.Printf("validate: %s: %d documents valid (k8s.io/api strict decoding and validation, kustomize schema)\n", dir, checked)
	}
	if failed {
		os.Exit(1)
	}
}

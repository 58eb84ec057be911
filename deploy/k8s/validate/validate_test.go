package main

import (
	"os"
	"path/filepath"
	"strings"
	"testing"
)

// brokenCopy copies the shipped manifests (../*.yaml) into a temporary
// directory and replaces old with new in one of them (old must occur).
func brokenCopy(t *testing.T, file, old, new string) string {
	t.Helper()
	dir := t.TempDir()
	sources, err := filepath.Glob(filepath.Join("..", "*.yaml"))
	if err != nil || len(sources) == 0 {
		t.Fatalf("no manifests in ..: %v", err)
	}
	for _, src := range sources {
		content, err := os.ReadFile(src)
		if err != nil {
			t.Fatal(err)
		}
		if filepath.Base(src) == file {
			if !strings.Contains(string(content), old) {
				t.Fatalf("%s does not contain %q: the test no longer breaks what it means to", file, old)
			}
			content = []byte(strings.Replace(string(content), old, new, 1))
		}
		if err := os.WriteFile(filepath.Join(dir, filepath.Base(src)), content, 0o644); err != nil {
			t.Fatal(err)
		}
	}
	return dir
}

func mustValidate(t *testing.T, dir string) []Problem {
	t.Helper()
	problems, _, err := validateDir(dir)
	if err != nil {
		t.Fatal(err)
	}
	return problems
}

// onlyProblem asserts exactly one problem and returns it.
func onlyProblem(t *testing.T, problems []Problem) Problem {
	t.Helper()
	if len(problems) != 1 {
		t.Fatalf("want exactly 1 problem, got %d: %v", len(problems), problems)
	}
	return problems[0]
}

func TestTheShippedManifestsAreValid(t *testing.T) {
	problems, checked, err := validateDir("..")
	if err != nil {
		t.Fatal(err)
	}
	if len(problems) != 0 {
		t.Fatalf("deploy/k8s: %v", problems)
	}
	// Service + Deployment + PDB, Service + Deployment, PVC, Job, Kustomization.
	if checked != 8 {
		t.Fatalf("checked %d documents, want 8 (a document was skipped or a new one is untested)", checked)
	}
}

func TestAnUnchangedCopyIsValid(t *testing.T) {
	dir := brokenCopy(t, "env-server.yaml", "replicas: 3", "replicas: 3")
	if problems := mustValidate(t, dir); len(problems) != 0 {
		t.Fatal(problems)
	}
}

func TestAKnownBadManifestIsRejectedWithFileDocumentAndField(t *testing.T) {
	cases := []struct {
		name, file, old, new string
		want                 Problem // File, Document, Kind, Name, Field compared; Message by substring
	}{
		{"a typo'd field", "env-server.yaml", "imagePullPolicy: IfNotPresent", "imagePullPolcy: IfNotPresent",
			Problem{File: "env-server.yaml", Document: 2, Kind: "Deployment", Name: "env-server",
				Field: "spec.template.spec.containers[0].imagePullPolcy", Message: "unknown field"}},
		{"a wrong type", "env-server.yaml", "replicas: 3", `replicas: "three"`,
			Problem{File: "env-server.yaml", Document: 2, Kind: "Deployment", Name: "env-server",
				Field: "spec.replicas", Message: "cannot be string (the type is int32)"}},
		{"a malformed quantity", "env-server.yaml", "limits: {memory: 256Mi}", "limits: {memory: 256MB}",
			Problem{File: "env-server.yaml", Document: 2, Kind: "Deployment", Name: "env-server",
				Field: "spec.template.spec.containers[0].resources.limits[memory]", Message: "quantities must match the regular expression"}},
		{"a wrong type in a list", "eval-server.yaml", "targetPort: grpc", "targetPort: [grpc]",
			Problem{File: "eval-server.yaml", Document: 1, Kind: "Service", Name: "eval-server",
				Field: "spec.ports[0].targetPort", Message: "cannot be array"}},
		{"a bad kind", "eval-server.yaml", "kind: Deployment", "kind: Deploymnt",
			Problem{File: "eval-server.yaml", Document: 2, Kind: "Deploymnt", Name: "eval-server",
				Field: "kind", Message: `unknown kind "Deploymnt" of apiVersion "apps/v1"`}},
		{"a kind in the wrong group", "runs-volume.yaml", "apiVersion: v1", "apiVersion: apps/v1",
			Problem{File: "runs-volume.yaml", Document: 1, Kind: "PersistentVolumeClaim", Name: "aeropilot-runs",
				Field: "kind", Message: `unknown kind "PersistentVolumeClaim" of apiVersion "apps/v1"`}},
		{"a Deployment without selector", "eval-server.yaml",
			"  selector:\n    matchLabels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: eval-server}\n  template:",
			"  template:",
			Problem{File: "eval-server.yaml", Document: 2, Kind: "Deployment", Name: "eval-server",
				Field: "spec.selector", Message: "Required value"}},
		{"a selector that misses the pods", "eval-server.yaml",
			"    matchLabels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: eval-server}",
			"    matchLabels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: eval}",
			Problem{File: "eval-server.yaml", Document: 2, Kind: "Deployment", Name: "eval-server",
				Field: "spec.template.metadata.labels", Message: "`selector` does not match template `labels`"}},
		{"a duplicate key", "runs-volume.yaml", "  accessModes: [ReadWriteMany]", "  accessModes: [ReadWriteMany]\n  accessModes: [ReadWriteOnce]",
			Problem{File: "runs-volume.yaml", Document: 1, Line: 11, Kind: "PersistentVolumeClaim", Name: "aeropilot-runs",
				Field: "accessModes", Message: "duplicate key"}},
		{"a request above its limit", "trainer-job.yaml", "limits: {memory: 1Gi}", "limits: {memory: 256Mi}",
			Problem{File: "trainer-job.yaml", Document: 1, Kind: "Job", Name: "aeropilot-train",
				Field:   "spec.template.spec.containers[0].resources.requests[memory]",
				Message: "must be less than or equal to memory limit of 256Mi"}},
		{"a mount of a volume the pod lacks", "trainer-job.yaml", "            - name: runs\n", "            - name: run\n",
			Problem{File: "trainer-job.yaml", Document: 1, Kind: "Job", Name: "aeropilot-train",
				Field: "spec.template.spec.containers[0].volumeMounts[0].name", Message: "Not found"}},
		{"a pod failure policy without restartPolicy Never", "trainer-job.yaml", "restartPolicy: Never", "restartPolicy: OnFailure",
			Problem{File: "trainer-job.yaml", Document: 1, Kind: "Job", Name: "aeropilot-train",
				Field: "spec.template.spec.restartPolicy", Message: `only "Never" is supported when podFailurePolicy is specified`}},
		{"a pod failure policy on a container that is not there", "trainer-job.yaml", "containerName: trainer", "containerName: train",
			Problem{File: "trainer-job.yaml", Document: 1, Kind: "Job", Name: "aeropilot-train",
				Field: "spec.podFailurePolicy.rules[0].onExitCodes.containerName", Message: "must be one of the container"}},
		{"a probe with two handlers", "env-server.yaml", "grpc: {port: 50051}\n", "grpc: {port: 50051}\n            tcpSocket: {port: 50051}\n",
			Problem{File: "env-server.yaml", Document: 2, Kind: "Deployment", Name: "env-server",
				Field: "spec.template.spec.containers[0].livenessProbe", Message: "may not specify more than 1 handler type"}},
		{"a PDB with both bounds", "env-server.yaml", "  maxUnavailable: 1\n", "  maxUnavailable: 1\n  minAvailable: 1\n",
			Problem{File: "env-server.yaml", Document: 3, Kind: "PodDisruptionBudget", Name: "env-server",
				Field: "spec", Message: "minAvailable and maxUnavailable cannot be both set"}},
		{"a name that is no DNS label", "env-server.yaml", "  name: env-server\n  labels", "  name: Env_Server\n  labels",
			Problem{File: "env-server.yaml", Document: 1, Kind: "Service", Name: "Env_Server",
				Field: "metadata.name", Message: "a DNS-1035 label must consist of lower case"}},
		{"a typo'd kustomization field", "kustomization.yaml", "resources:", "resource:",
			Problem{File: "kustomization.yaml", Document: 1, Kind: "Kustomization",
				Field: "resource", Message: "unknown field (not in kustomize's Kustomization type)"}},
		{"a kustomization resource that is not there", "kustomization.yaml", "  - trainer-job.yaml", "  - trainer.yaml",
			Problem{File: "kustomization.yaml", Document: 1, Kind: "Kustomization",
				Field: "resources[3]", Message: "trainer.yaml: no such file or directory"}},
		{"a document without apiVersion", "runs-volume.yaml", "apiVersion: v1\n", "",
			Problem{File: "runs-volume.yaml", Document: 1, Kind: "PersistentVolumeClaim", Name: "aeropilot-runs",
				Field: "apiVersion", Message: "Required value"}},
	}
	for _, c := range cases {
		t.Run(c.name, func(t *testing.T) {
			got := onlyProblem(t, mustValidate(t, brokenCopy(t, c.file, c.old, c.new)))
			w := c.want
			if got.File != w.File || got.Document != w.Document || got.Kind != w.Kind || got.Name != w.Name || got.Field != w.Field {
				t.Errorf("got %+v,\nwant File %s Document %d Kind %s Name %s Field %s", got, w.File, w.Document, w.Kind, w.Name, w.Field)
			}
			if w.Line != 0 && got.Line != w.Line {
				t.Errorf("line %d, want %d (%v)", got.Line, w.Line, got)
			}
			if !strings.Contains(got.Message, w.Message) {
				t.Errorf("message %q does not contain %q", got.Message, w.Message)
			}
			if s := got.String(); !strings.Contains(s, w.File) || !strings.Contains(s, w.Field) {
				t.Errorf("the printed problem %q names neither file nor field", s)
			}
			t.Log(got)
		})
	}
}

func TestEveryUnknownFieldOfADocumentIsReported(t *testing.T) {
	dir := brokenCopy(t, "runs-volume.yaml", "  accessModes: [ReadWriteMany]",
		"  accesModes: [ReadWriteMany]\n  storageClas: fast")
	problems := mustValidate(t, dir)
	fields := map[string]bool{}
	for _, p := range problems {
		fields[p.Field] = true
	}
	if len(problems) != 2 || !fields["spec.accesModes"] || !fields["spec.storageClas"] {
		t.Fatalf("want the two unknown fields spec.accesModes and spec.storageClas, got %v", problems)
	}
}

func TestDocumentsAreNumberedWithTheirFirstLine(t *testing.T) {
	docs := splitDocuments([]byte("# comment\na: 1\n---\nb: 2\n--- # next\n\n---\nc: 3\n"))
	if len(docs) != 3 {
		t.Fatalf("want 3 documents (the empty one dropped), got %d", len(docs))
	}
	for i, want := range []struct {
		line int
		text string
	}{{1, "# comment\na: 1\n"}, {4, "b: 2\n"}, {8, "c: 3\n"}} {
		if docs[i].index != i+1 || docs[i].firstLine != want.line || string(docs[i].text) != want.text {
			t.Errorf("document %d: got index %d line %d %q, want line %d %q", i+1, docs[i].index,
				docs[i].firstLine, docs[i].text, want.line, want.text)
		}
	}
}

func TestADirectoryWithoutManifestsFails(t *testing.T) {
	if problems := mustValidate(t, t.TempDir()); len(problems) != 1 {
		t.Fatalf("want one problem for an empty directory, got %v", problems)
	}
}

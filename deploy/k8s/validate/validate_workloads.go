package main

import (
	"fmt"

	appsv1 "k8s.io/api/apps/v1"
	batchv1 "k8s.io/api/batch/v1"
	corev1 "k8s.io/api/core/v1"
	apivalidation "k8s.io/apimachinery/pkg/api/validation"
	metav1 "k8s.io/apimachinery/pkg/apis/meta/v1"
	metavalidation "k8s.io/apimachinery/pkg/apis/meta/v1/validation"
	"k8s.io/apimachinery/pkg/labels"
	"k8s.io/apimachinery/pkg/util/intstr"
	"k8s.io/apimachinery/pkg/util/validation/field"
)

// validateDeploymentSpec follows apps/validation.ValidateDeploymentSpec:
// a selector is required, not empty, and must select the pod template.
func validateDeploymentSpec(spec *appsv1.DeploymentSpec, path *field.Path) field.ErrorList {
	var errs field.ErrorList
	if spec.Replicas != nil {
		errs = append(errs, apivalidation.ValidateNonnegativeField(int64(*spec.Replicas), path.Child("replicas"))...)
	}
	errs = append(errs, validateSelectorOfTemplate(spec.Selector, &spec.Template, "deployment", path)...)
	errs = append(errs, validateRestartPolicy(spec.Template.Spec.RestartPolicy,
		[]corev1.RestartPolicy{corev1.RestartPolicyAlways}, path.Child("template", "spec", "restartPolicy"))...)
	errs = append(errs, validatePodSpec(&spec.Template.Spec, path.Child("template", "spec"))...)
	if ru := spec.Strategy.RollingUpdate; ru != nil {
		ruPath := path.Child("strategy", "rollingUpdate")
		if spec.Strategy.Type != "" && spec.Strategy.Type != appsv1.RollingUpdateDeploymentStrategyType {
			errs = append(errs, field.Forbidden(ruPath, "may not be specified when strategy `type` is '"+string(spec.Strategy.Type)+"'"))
		}
		errs = append(errs, validateIntOrPercent(ru.MaxUnavailable, ruPath.Child("maxUnavailable"))...)
		errs = append(errs, validateIntOrPercent(ru.MaxSurge, ruPath.Child("maxSurge"))...)
		if isZero(ru.MaxUnavailable) && isZero(ru.MaxSurge) {
			errs = append(errs, field.Invalid(ruPath.Child("maxUnavailable"), ru.MaxUnavailable.String(),
				"may not be 0 when `maxSurge` is 0"))
		}
	}
	return errs
}

// validateJobSpec follows batch/validation.ValidateJobSpec for a Job whose
// selector the API server generates (manualSelector unset).
func validateJobSpec(spec *batchv1.JobSpec, path *field.Path) field.ErrorList {
	var errs field.ErrorList
	for name, value := range map[string]*int32{"parallelism": spec.Parallelism, "completions": spec.Completions, "backoffLimit": spec.BackoffLimit} {
		if value != nil {
			errs = append(errs, apivalidation.ValidateNonnegativeField(int64(*value), path.Child(name))...)
		}
	}
	if spec.ActiveDeadlineSeconds != nil && *spec.ActiveDeadlineSeconds <= 0 {
		errs = append(errs, field.Invalid(path.Child("activeDeadlineSeconds"), *spec.ActiveDeadlineSeconds, "must be greater than 0"))
	}
	if spec.Selector != nil && (spec.ManualSelector == nil || !*spec.ManualSelector) {
		errs = append(errs, field.Invalid(path.Child("selector"), spec.Selector,
			"`selector` will be auto-generated"))
	}
	restart := path.Child("template", "spec", "restartPolicy")
	errs = append(errs, validateRestartPolicy(spec.Template.Spec.RestartPolicy,
		[]corev1.RestartPolicy{corev1.RestartPolicyOnFailure, corev1.RestartPolicyNever}, restart)...)
	if spec.PodFailurePolicy != nil {
		if spec.Template.Spec.RestartPolicy != corev1.RestartPolicyNever {
			errs = append(errs, field.Invalid(restart, spec.Template.Spec.RestartPolicy,
				"only \"Never\" is supported when podFailurePolicy is specified"))
		}
		errs = append(errs, validatePodFailurePolicy(spec, path.Child("podFailurePolicy"))...)
	}
	if spec.PodReplacementPolicy != nil && *spec.PodReplacementPolicy == batchv1.TerminatingOrFailed && spec.PodFailurePolicy != nil {
		errs = append(errs, field.NotSupported(path.Child("podReplacementPolicy"), *spec.PodReplacementPolicy,
			[]string{string(batchv1.Failed)}))
	}
	errs = append(errs, validatePodSpec(&spec.Template.Spec, path.Child("template", "spec"))...)
	return errs
}

// validatePodFailurePolicy follows batch/validation.validatePodFailurePolicy:
// each rule has exactly one requirement; exit-code rules name containers
// of the template and codes (0 is never a failure).
func validatePodFailurePolicy(spec *batchv1.JobSpec, path *field.Path) field.ErrorList {
	var errs field.ErrorList
	containers := map[string]bool{}
	for _, c := range spec.Template.Spec.Containers {
		containers[c.Name] = true
	}
	for i, rule := range spec.PodFailurePolicy.Rules {
		rulePath := path.Child("rules").Index(i)
		switch rule.Action {
		case batchv1.PodFailurePolicyActionIgnore, batchv1.PodFailurePolicyActionFailJob,
			batchv1.PodFailurePolicyActionCount, batchv1.PodFailurePolicyActionFailIndex:
		default:
			errs = append(errs, field.NotSupported(rulePath.Child("action"), rule.Action, []string{
				string(batchv1.PodFailurePolicyActionIgnore), string(batchv1.PodFailurePolicyActionFailJob),
				string(batchv1.PodFailurePolicyActionCount), string(batchv1.PodFailurePolicyActionFailIndex)}))
		}
		switch {
		case rule.OnExitCodes != nil && len(rule.OnPodConditions) > 0:
			errs = append(errs, field.Invalid(rulePath, field.OmitValueType{}, "specifying both OnExitCodes and OnPodConditions is not supported"))
		case rule.OnExitCodes == nil && len(rule.OnPodConditions) == 0:
			errs = append(errs, field.Invalid(rulePath, field.OmitValueType{}, "specifying one of OnExitCodes and OnPodConditions is required"))
		}
		if codes := rule.OnExitCodes; codes != nil {
			codesPath := rulePath.Child("onExitCodes")
			if codes.ContainerName != nil && !containers[*codes.ContainerName] {
				errs = append(errs, field.Invalid(codesPath.Child("containerName"), *codes.ContainerName,
					"must be one of the container or initContainer names in the pod template"))
			}
			if codes.Operator != batchv1.PodFailurePolicyOnExitCodesOpIn && codes.Operator != batchv1.PodFailurePolicyOnExitCodesOpNotIn {
				errs = append(errs, field.NotSupported(codesPath.Child("operator"), codes.Operator,
					[]string{string(batchv1.PodFailurePolicyOnExitCodesOpIn), string(batchv1.PodFailurePolicyOnExitCodesOpNotIn)}))
			}
			if len(codes.Values) == 0 {
				errs = append(errs, field.Invalid(codesPath.Child("values"), codes.Values, "at least one value is required"))
			}
			for j, v := range codes.Values {
				if v == 0 && codes.Operator == batchv1.PodFailurePolicyOnExitCodesOpIn {
					errs = append(errs, field.Invalid(codesPath.Child("values").Index(j), v,
						"must not be 0 for the In operator"))
				}
			}
		}
		for j, condition := range rule.OnPodConditions {
			if condition.Type == "" {
				errs = append(errs, field.Required(rulePath.Child("onPodConditions").Index(j).Child("type"), ""))
			}
		}
	}
	return errs
}

// validateSelectorOfTemplate: a required, non-empty, valid label selector
// that selects the template's labels.
func validateSelectorOfTemplate(selector *metav1.LabelSelector, template *corev1.PodTemplateSpec, owner string, path *field.Path) field.ErrorList {
	var errs field.ErrorList
	errs = append(errs, metavalidation.ValidateLabels(template.Labels, path.Child("template", "metadata", "labels"))...)
	if selector == nil {
		return append(errs, field.Required(path.Child("selector"), ""))
	}
	errs = append(errs, metavalidation.ValidateLabelSelector(selector, metavalidation.LabelSelectorValidationOptions{}, path.Child("selector"))...)
	if len(selector.MatchLabels)+len(selector.MatchExpressions) == 0 {
		return append(errs, field.Invalid(path.Child("selector"), selector, "empty selector is invalid for "+owner))
	}
	parsed, err := metav1.LabelSelectorAsSelector(selector)
	if err != nil {
		return errs // already reported by ValidateLabelSelector
	}
	if !parsed.Matches(labels.Set(template.Labels)) {
		errs = append(errs, field.Invalid(path.Child("template", "metadata", "labels"), template.Labels,
			"`selector` does not match template `labels`"))
	}
	return errs
}

func validateRestartPolicy(policy corev1.RestartPolicy, allowed []corev1.RestartPolicy, path *field.Path) field.ErrorList {
	if policy == "" {
		if len(allowed) == 1 {
			return nil // the API server defaults it to the only allowed value
		}
		return field.ErrorList{field.Required(path, fmt.Sprintf("one of %v", allowed))}
	}
	for _, a := range allowed {
		if policy == a {
			return nil
		}
	}
	names := make([]string, len(allowed))
	for i, a := range allowed {
		names[i] = string(a)
	}
	return field.ErrorList{field.NotSupported(path, policy, names)}
}

func isZero(v *intstr.IntOrString) bool {
	if v == nil {
		return false // unset: the API server defaults both to 25 %
	}
	return v.String() == "0" || v.String() == "0%"
}
